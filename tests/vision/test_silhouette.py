"""The silhouettes: the hand's wrist cut and per-posture closing, the lying pear, the fist over a tool's handle."""

import mujoco
import numpy as np
import pytest

from icub_aff_sim.core.names import POSTURES
from icub_aff_sim.sim.scene import build_scene
from icub_aff_sim.vision import features, silhouette
from icub_aff_sim.vision.silhouette import Imaginer
from icub_aff_sim.vision.view_plan import view_plan


def _no_smoothing(monkeypatch):
    monkeypatch.setattr(silhouette, "HAND_CLOSING_PX", dict.fromkeys(POSTURES, 0))
    monkeypatch.setattr(silhouette, "HAND_OPENING_PX", dict.fromkeys(POSTURES, 0))


def _palm_pixels(imaginer) -> np.ndarray:
    """Per pixel of the current view, whether the eye sees the palm there (the wrist
    cut's body), from a segmentation render of the scene as it is posed."""

    imaginer.renderer.update_scene(imaginer.scene.data, camera=imaginer.camera)
    seg = imaginer.renderer.render()
    return np.isin(seg[..., 0], imaginer._cut_geoms()) & (seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM))


@pytest.mark.parametrize(("shape", "index"), [("bent", 0), ("straight", 1)])
def test_the_hand_silhouette_starts_past_the_wrist(monkeypatch, shape, index):
    """The wrist cut leaves out exactly the palm's pixels whose surface lies within
    HAND_WRIST_CUT_M of the wrist, and nothing else (before the closing and opening):
    the thumb, whose base lies over the palm's lower part, stays whole."""
    view = view_plan(shape, "published", 0)[index]
    _no_smoothing(monkeypatch)
    limit = silhouette.HAND_WRIST_CUT_M
    imaginer = Imaginer(shape)
    try:
        cut = imaginer.render(view)
        x = imaginer._hand_x()
        palm = _palm_pixels(imaginer)
        monkeypatch.setattr(silhouette, "HAND_WRIST_CUT_M", 0.0)
        whole = imaginer.render(view)
    finally:
        imaginer.close()
    assert silhouette.HAND_WRIST_CUT_M == 0.0 and cut.sum() > 0
    assert limit > 0 and silhouette.HAND_WRIST_CUT_BODY == "l_hand_palm_link"
    assert not (cut & ~whole).any()  # a cut only removes
    removed = whole & ~cut
    # measured: the wrist stub, 87 of 1892 px (bent) and 93 of 1669 px (straight)
    assert 0.02 * whole.sum() < removed.sum() < 0.2 * whole.sum()
    np.testing.assert_array_equal(removed, whole & palm & (x < limit))
    # what stays below the cut is the thumb's base, not the palm
    below = cut & (x < limit)
    assert below.sum() > 0.1 * whole.sum() and not (below & palm).any()  # measured: 539, 546 px
    if shape == "bent":  # the removed pixels are the palm's end at the wrist: rounder
        assert features.describe(cut)["eccentricity"] > features.describe(whole)["eccentricity"] + 0.03


def test_each_posture_has_its_own_closing():
    """HAND_CLOSING_PX is read per posture: the same raw mask comes out of the straight
    hand's imaginer closed by its closing, and of the bent hand's by the bent one's."""
    assert set(silhouette.HAND_CLOSING_PX) == set(POSTURES) == set(silhouette.HAND_OPENING_PX)
    assert silhouette.HAND_CLOSING_PX["straight"] > silhouette.HAND_CLOSING_PX["bent"]
    mask = np.zeros((240, 320), bool)
    mask[80:160, 100:140] = True
    mask[80:160, 150:190] = True  # two blocks 10 px apart: a gap between two fingers
    mask[80:100, 140:150] = True  # joined at one end, so the gap is a notch of the contour
    out = {}
    for shape in ("straight", "bent"):
        imaginer = Imaginer(shape)
        try:
            assert imaginer.closing == silhouette.HAND_CLOSING_PX[shape]
            out[shape] = imaginer.smooth(mask)
        finally:
            imaginer.close()
    assert out["straight"][120, 145]  # the straight hand's closing (21 px) fills a 10 px gap
    assert not out["bent"][120, 145]  # the bent hand's (7 px) leaves it: its L stays open


def test_the_closing_does_not_glue_a_silhouette_to_the_border():
    imaginer = Imaginer("straight")
    try:
        mask = np.zeros((240, 320), bool)
        mask[100:140, 3:12] = True  # 3 px from the left border
        assert not features.touches_border(imaginer.smooth(mask))
    finally:
        imaginer.close()


def test_the_pear_lies_on_its_side_in_its_views_only():
    imaginer = Imaginer("pear")
    try:
        imaginer.pose(view_plan("pear", "published", 0)[0])
        sc = imaginer.scene
        axis = sc.data.xmat[sc.model.geom_bodyid[sc.object_geoms[0]]].reshape(3, 3)[:, 2]
        assert abs(axis[2]) < 1e-6  # the pear's axis of revolution is horizontal
    finally:
        imaginer.close()
    # the trials' scene is not the imagination's: there the pear stands
    scene = build_scene("straight", "pear", table=True)
    scene.place_object(-0.37, -0.2, 0.3)
    axis = scene.data.xmat[scene.model.geom_bodyid[scene.object_geoms[0]]].reshape(3, 3)[:, 2]
    assert axis[2] == pytest.approx(1.0)


def test_the_fist_hides_the_handle_of_a_held_tool(monkeypatch):
    view = next(v for v in view_plan("stick", "published", 0) if v.label == "over the table")
    seen = Imaginer("stick")
    monkeypatch.setattr(silhouette, "TOOL_OCCLUDED_BY_ROBOT", False)
    bare = Imaginer("stick")
    try:
        behind, alone = seen.render(view), bare.render(view)
    finally:
        seen.close()
        bare.close()
    assert not (behind & ~alone).any()  # the robot only hides, it is never in the mask
    assert 0.02 * alone.sum() < (alone & ~behind).sum() < 0.5 * alone.sum()
