"""Shape descriptors on analytic shapes drawn with OpenCV, and mask loading."""

from __future__ import annotations

import math
import re

import cv2
import mujoco
import numpy as np
import pytest

from icub_aff_sim.core.errors import FeatureError
from icub_aff_sim.core.names import DESCRIPTORS
from icub_aff_sim.models import eye
from icub_aff_sim.vision.features import (
    _defect_depths_numpy,
    describe,
    describe_image,
    load_mask,
    touches_border,
)

SIZE = 400


def blank() -> np.ndarray:
    return np.zeros((SIZE, SIZE), np.uint8)


def disc(radius: int = 100, center: tuple[int, int] = (200, 200)) -> np.ndarray:
    mask = blank()
    cv2.circle(mask, center, radius, 255, -1)
    return mask


def square(side: int = 200, angle_deg: float = 0.0) -> np.ndarray:
    mask = blank()
    if angle_deg == 0.0:
        lo = (SIZE - side) // 2
        mask[lo : lo + side, lo : lo + side] = 255
        return mask
    angles = np.deg2rad(angle_deg + np.array([45.0, 135.0, 225.0, 315.0]))
    half_diag = side / math.sqrt(2.0)
    corners = np.stack([200 + half_diag * np.cos(angles), 200 + half_diag * np.sin(angles)], 1)
    cv2.fillPoly(mask, [corners.round().astype(np.int32)], 255)
    return mask


def ellipse(a: int = 120, b: int = 40) -> np.ndarray:
    mask = blank()
    cv2.ellipse(mask, (200, 200), (a, b), 0, 0, 360, 255, -1)
    return mask


def notched_square(depth: int) -> np.ndarray:
    """A 200 px square with 40 px wide notches ``depth`` px deep in three of its edges."""
    mask = square()
    mask[100 : 100 + depth, 180:220] = 0  # top
    mask[300 - depth : 300, 180:220] = 0  # bottom
    mask[180:220, 100 : 100 + depth] = 0  # left
    return mask


def noise_blob(seed: int = 43) -> np.ndarray:
    """Random 60x60 salt noise: its largest contour touches itself (1-px bridges)."""
    rng = np.random.default_rng(seed)
    mask = (rng.random((60, 60)) > 0.45).astype(np.uint8) * 255
    mask[0, :] = mask[-1, :] = mask[:, 0] = mask[:, -1] = 0
    return mask


def largest_contour(mask: np.ndarray) -> np.ndarray:
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    return max(contours, key=cv2.contourArea)


def test_keys_in_vocabulary_order_and_python_floats():
    d = describe(disc())
    assert tuple(d) == DESCRIPTORS
    assert all(type(v) is float for v in d.values())


def test_disc():
    d = describe(disc())
    assert d["circularity"] == pytest.approx(0.991, abs=0.005)
    assert d["eccentricity"] > 0.999
    assert d["squareness"] == pytest.approx(math.pi / 4, abs=0.005)
    assert d["convexity_defects"] == 0.0
    # The 8-connected pixel contour is ~5.5 % longer than the true circle (staircase), so
    # compactness and convexity are biased low, independently of the resolution.
    assert d["compactness"] == pytest.approx(0.893, abs=0.005)
    assert d["convexity"] == pytest.approx(0.900, abs=0.005)


def test_disc_moments_are_isotropic_and_even():
    d = describe(disc())
    assert d["nu20"] == pytest.approx(1 / (4 * math.pi), rel=1e-3)  # analytic disc value
    assert d["nu20"] == pytest.approx(d["nu02"], rel=1e-9)
    for name in ("nu11", "nu30", "nu21", "nu12", "nu03"):
        assert abs(d[name]) < 1e-12


def test_axis_aligned_square():
    d = describe(square())
    assert d["squareness"] == pytest.approx(1.0, abs=1e-9)
    assert d["convexity"] == pytest.approx(1.0, abs=1e-9)
    assert d["compactness"] == pytest.approx(math.pi / 4, abs=1e-6)
    assert d["eccentricity"] == pytest.approx(1.0, abs=1e-6)
    assert d["nu20"] == pytest.approx(1 / 12, rel=1e-6)


def test_rotated_square():
    d = describe(square(angle_deg=30.0))
    assert d["squareness"] > 0.98
    assert d["eccentricity"] > 0.999
    assert d["convexity_defects"] == 0.0


def test_ellipse():
    d = describe(ellipse(120, 40))
    assert d["eccentricity"] == pytest.approx(40 / 120, abs=0.02)
    assert d["circularity"] == pytest.approx(40 / 120, abs=0.01)
    assert d["squareness"] == pytest.approx(math.pi / 4, abs=0.01)
    assert d["nu20"] > 8 * d["nu02"]  # (a / b)^2 = 9 for a filled ellipse
    assert abs(d["nu11"]) < 1e-6


@pytest.mark.parametrize(("depth", "count"), [(30, 3.0), (4, 0.0)])
def test_notch_defects(depth, count):
    assert describe(notched_square(depth))["convexity_defects"] == count


def test_self_touching_contour_does_not_crash():
    mask = noise_blob()
    contour = largest_contour(mask)
    hull = cv2.convexHull(contour, returnPoints=False)
    with pytest.raises(cv2.error, match="not monotonous"):
        cv2.convexityDefects(contour, hull)  # the OpenCV behaviour the fallback covers
    d = describe(mask)
    assert all(math.isfinite(v) for v in d.values())
    assert d["convexity_defects"] == 3.0


@pytest.mark.parametrize("mask", [notched_square(30), noise_blob()], ids=["notched", "noise"])
def test_numpy_defects_match_opencv_on_sorted_hull(mask):
    contour = largest_contour(mask)
    hull = np.sort(cv2.convexHull(contour, returnPoints=False), axis=0)
    ours = np.sort(_defect_depths_numpy(contour.reshape(-1, 2), hull.ravel()))
    theirs = np.sort(cv2.convexityDefects(contour, hull).reshape(-1, 4)[:, 3] / 256.0)
    np.testing.assert_allclose(ours, theirs, atol=1 / 256)


def test_jagged_random_blob_is_finite():
    rng = np.random.default_rng(7)
    angles = np.sort(rng.uniform(0, 2 * np.pi, 300))
    radii = rng.uniform(20, 180, 300)
    points = np.stack([200 + radii * np.cos(angles), 200 + radii * np.sin(angles)], 1)
    mask = blank()
    cv2.fillPoly(mask, [points.round().astype(np.int32)], 255)
    d = describe(mask)
    assert all(math.isfinite(v) for v in d.values())
    assert d["convexity_defects"] > 10
    assert 0 < d["convexity"] < 1 and 0 < d["compactness"] < 0.2


def test_any_numeric_dtype_nonzero_is_foreground():
    ref = describe(disc())
    assert describe(disc() > 0) == ref
    assert describe(disc().astype(np.float64) * -0.5) == ref


def test_largest_blob_is_used():
    both = disc(100, (150, 200))
    both[10:60, 330:390] = 255
    assert describe(both) == describe(disc(100, (150, 200)))


@pytest.mark.parametrize(
    ("mask", "message"),
    [
        (blank(), "empty silhouette"),
        (np.zeros((0, 0)), "non-empty 2-D"),
        (np.zeros((SIZE, SIZE, 3), np.uint8), "2-D"),
    ],
    ids=["empty", "zero-size", "3-d"],
)
def test_bad_masks(mask, message):
    with pytest.raises(FeatureError, match=message):
        describe(mask)


def test_three_pixel_mask_is_degenerate():
    mask = blank()
    mask[50, 50:53] = 1
    with pytest.raises(FeatureError, match="degenerate"):
        describe(mask)


def test_touches_border():
    assert not touches_border(disc())
    assert touches_border(disc(), margin=101)
    mask = blank()
    mask[SIZE - 3, 200] = 1
    assert not touches_border(mask)
    assert touches_border(mask, margin=3)
    mask[200, 0] = 1
    assert touches_border(mask)
    assert not touches_border(mask, margin=0)
    with pytest.raises(FeatureError):
        touches_border(mask, margin=-1)


def noisy_disc(seed: int = 0) -> np.ndarray:
    """A disc with 10 % salt-and-pepper noise in a 4 px band around its edge."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[:SIZE, :SIZE]
    band = np.abs(np.hypot(xx - 200, yy - 200) - 100) < 2
    mask = disc()
    flips = band & (rng.random(mask.shape) < 0.1)
    mask[flips] = 255 - mask[flips]
    return mask


def test_median_filter_cleans_png_edges(tmp_path):
    path = tmp_path / "noisy.png"
    cv2.imwrite(str(path), noisy_disc())
    raw = describe_image(path, smooth=0)["compactness"]
    clean = describe_image(path, smooth=5)["compactness"]
    assert raw < 0.6  # measured 0.547: the noise roughly doubles the perimeter
    assert clean == pytest.approx(describe(disc())["compactness"], abs=0.01)  # 0.887
    np.testing.assert_array_equal(load_mask(path, smooth=4), load_mask(path, smooth=5))
    np.testing.assert_array_equal(load_mask(path, smooth=1), load_mask(path, smooth=0))


def test_jpeg_artefacts(tmp_path):
    path = tmp_path / "disc.jpg"
    cv2.imwrite(str(path), disc(), [cv2.IMWRITE_JPEG_QUALITY, 10])
    raw = describe_image(path, threshold=20, smooth=0)["compactness"]
    clean = describe_image(path, threshold=20, smooth=5)["compactness"]
    assert raw < 0.7  # measured 0.591
    assert clean == pytest.approx(describe(disc())["compactness"], abs=0.025)  # 0.873


def test_threshold_is_honoured(tmp_path):
    image = blank()
    cv2.circle(image, (200, 200), 150, 60, -1)
    cv2.circle(image, (200, 200), 50, 120, -1)
    path = tmp_path / "grey.png"
    cv2.imwrite(str(path), image)
    assert load_mask(path, threshold=20).dtype == bool
    np.testing.assert_array_equal(load_mask(path, threshold=59, smooth=0), image >= 60)
    np.testing.assert_array_equal(load_mask(path, threshold=60, smooth=0), image >= 120)
    assert not load_mask(path, threshold=120, smooth=0).any()


def test_unreadable_files(tmp_path):
    missing = tmp_path / "missing.png"
    with pytest.raises(FeatureError, match=re.escape(f"cannot read image {missing}: no such file")):
        load_mask(missing)
    text = tmp_path / "not_an_image.png"
    text.write_text("hello")
    with pytest.raises(FeatureError, match=re.escape(f"cannot read image {text}: ")):
        describe_image(text)


@pytest.mark.parametrize(("threshold", "smooth"), [(-1, 5), (255, 5), (20, -1)])
def test_bad_parameters(tmp_path, threshold, smooth):
    with pytest.raises(FeatureError):
        load_mask(tmp_path / "whatever.png", threshold=threshold, smooth=smooth)


def test_disc_and_rectangle_of_known_size_give_the_hand_computed_descriptors():
    disc = np.zeros((240, 320), np.uint8)
    cv2.circle(disc, (160, 120), 40, 1, -1)
    d = describe(disc)
    # an 8-connected contour of a disc is longer than the circle by the mean chain step
    # 8 (sqrt 2 - 1) / pi = 1.055 (over all directions): convexity and compactness
    # are both (2 pi r / perimeter)^2 = 0.899
    staircase = (math.pi / (8 * (math.sqrt(2) - 1))) ** 2
    assert d["convexity"] == pytest.approx(staircase, abs=0.01)
    assert d["compactness"] == pytest.approx(staircase, abs=0.02)
    assert d["eccentricity"] == pytest.approx(1.0, abs=0.01)
    assert d["circularity"] == pytest.approx(1.0, abs=0.03)
    assert d["squareness"] == pytest.approx(math.pi / 4, abs=0.02)
    rect = np.zeros((240, 320), np.uint8)
    rect[100:141, 60:261] = 1  # 201 x 41 px
    r = describe(rect)
    w, h = 200.0, 40.0  # the contour runs through the outer pixels' centres
    assert r["squareness"] == pytest.approx(1.0, abs=1e-6)
    assert r["convexity"] == pytest.approx(1.0, abs=1e-6)
    assert r["compactness"] == pytest.approx(4 * math.pi * w * h / (2 * (w + h)) ** 2, rel=1e-3)
    assert r["circularity"] == pytest.approx(w * h / (math.pi * (w * w + h * h) / 4), rel=1e-3)
    # the central moment nu20 of a w x h rectangle: (w^2 / 12) / (w h)
    assert r["nu20"] == pytest.approx((w * w / 12) / (w * h), rel=0.02)


def test_rendered_shapes_of_known_size_in_the_eye(tmp_path):
    """A disc and a rectangle drawn by the eye camera keep the descriptors computed by hand."""
    xml = f"""<mujoco><visual><global offwidth="640" offheight="480"/></visual><worldbody>
      <camera name="c" pos="0 0 1" fovy="{eye.fovy_deg()}"/>
      <geom name="disc" type="cylinder" size="0.1 0.001" pos="-0.25 0 0"/>
      <geom name="box" type="box" size="0.12 0.03 0.001" pos="0.2 0 0"/></worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    r = mujoco.Renderer(m, 240, 320)
    r.enable_segmentation_rendering()
    r.update_scene(d, camera="c")
    seg = r.render()
    r.close()
    disc = describe(seg[..., 0] == m.geom("disc").id)
    box = describe(seg[..., 0] == m.geom("box").id)
    assert disc["eccentricity"] == pytest.approx(1.0, abs=0.02)
    assert disc["circularity"] == pytest.approx(1.0, abs=0.05)
    assert disc["squareness"] == pytest.approx(math.pi / 4, abs=0.03)
    # 24 x 6 cm at 1 m through fy = 219: 52.6 x 13.1 px
    w, h = 0.24 * eye.EYE_FY, 0.06 * eye.EYE_FY
    assert box["squareness"] == pytest.approx(1.0, abs=0.03)
    assert box["circularity"] == pytest.approx(w * h / (math.pi * (w * w + h * h) / 4), rel=0.08)
    assert box["compactness"] == pytest.approx(4 * math.pi * w * h / (2 * (w + h)) ** 2, rel=0.08)
