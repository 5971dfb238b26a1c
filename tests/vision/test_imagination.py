"""The imagination: the robot's eye, silhouettes of every shape, their descriptors, outputs."""

import math
import os
from pathlib import Path

import cv2
import mujoco
import numpy as np
import pyarrow.parquet as pq
import pytest

from icub_aff_sim.core.errors import ConfigError, UnknownNameError
from icub_aff_sim.models import eye
from icub_aff_sim.models.postures import ARM_HOME_DEG, ARM_JOINTS
from icub_aff_sim.sim.scene import EYE_CAMERA, build_scene
from icub_aff_sim.vision import features, imagination
from icub_aff_sim.vision.imagination import (
    PUBLISHED_VIEWS,
    Imaginer,
    gaze_at,
    imagine,
    view_plan,
    write_imagination,
)

SHAPES = ["straight", "arched", "bent", "stick", "rake", "hook", "pear", "ylego", "lemon", "wball"]
_REAL = os.environ.get("ICUB_AFF_SIM_REAL_DATA") or str(
    Path(__file__).resolve().parents[2].parent / "shared" / "datasets" / "hand-posture-affordances")
HANDS_CSV = Path(_REAL) / "hands_2017-03-27_145111.csv"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("imagination")
    result = imagine(SHAPES, "published", seed=0, progress=False)
    write_imagination(result, out)
    return out, result


def test_published_views_are_rendered_and_written(run):
    out, result = run
    assert result.failures == []
    assert result.counts == {"straight": 15, "arched": 15, "bent": 13, "stick": 13, "rake": 13,
                             "hook": 13, "pear": 12, "ylego": 13, "lemon": 12, "wball": 12}
    pngs = sorted(out.glob("*/*.png"))
    assert len(pngs) == 131
    mask = cv2.imread(str(out / "bent" / "007.png"), cv2.IMREAD_GRAYSCALE)
    assert mask.shape == (240, 320) and set(np.unique(mask)) == {0, 255}
    table = pq.read_table(out / "views.parquet")
    assert table.num_rows == 131
    assert table.column_names[:3] == ["shape", "view", "convexity"]
    assert (out / "views.csv").read_text().count("\n") == 132
    sheet = cv2.imread(str(out / "contact_sheet.png"))
    assert sheet.shape[0] > 10 * 90  # one row per shape


def test_descriptors_show_the_pattern_of_the_real_robot(run):
    out, _ = run
    df = pq.read_table(out / "views.parquet").to_pandas()
    mean = df.groupby("shape").mean(numeric_only=True)
    ecc, conv, comp = mean["eccentricity"], mean["convexity"], mean["compactness"]
    # the straight hand is elongated and convex, arched and bent are not (docs/reference.md section 4)
    assert ecc["straight"] < min(ecc["arched"], ecc["bent"])
    assert conv["straight"] > max(conv["arched"], conv["bent"])
    # the stick is the most elongated, most convex tool; the rake and hook are concave
    assert ecc["stick"] < min(ecc["rake"], ecc["hook"])
    assert conv["stick"] > max(conv["rake"], conv["hook"])
    # objects are compact, manipulators are not
    manip = ["straight", "arched", "bent", "stick", "rake", "hook"]
    assert min(comp[o] for o in ("pear", "ylego", "lemon", "wball")) > comp[manip].max()
    # the ball is round from any side
    assert ecc["wball"] > 0.95


def test_the_default_plan_is_the_published_view_list():
    for posture, changes in PUBLISHED_VIEWS.items():
        plan = view_plan(posture, "published", seed=0)
        assert len(plan) == {"straight": 15, "arched": 15, "bent": 13}[posture]
        for view, change in zip(plan, changes, strict=True):
            expected = list(ARM_HOME_DEG)
            for joint, value in change.items():
                expected[ARM_JOINTS.index(joint)] = value
            assert view.arm_deg == tuple(expected)
    bent = view_plan("bent", "published", seed=0)
    assert bent[12].label == "shoulder_pitch -60, wrist_pitch -40, wrist_yaw -8"
    assert bent[12].arm_deg == (-60.0, 60.0, 0.0, 40.0, 0.0, -40.0, -8.0)
    for shape in ("stick", "pear", "lemon", "wball"):
        assert len(view_plan(shape, "published", seed=0)) >= 12


@pytest.mark.skipif(not HANDS_CSV.exists(), reason="published dataset not found next to the repo")
def test_published_view_list_matches_the_logged_arm_joints():
    rows = [line.split(";") for line in HANDS_CSV.read_text().splitlines()[1:]]
    names = {"straight": "straight", "fortyfive": "arched", "bent": "bent"}
    logged: dict[str, list] = {}
    for r in rows:
        logged.setdefault(names[r[0].strip('"')], []).append([float(v) for v in r[14:21]])
    for posture, poses in logged.items():
        plan = view_plan(posture, "published", seed=0)
        assert np.allclose([v.arm_deg for v in plan], poses, atol=0.2)


def test_eye_pose_is_iKin_chain_and_follows_neck_yaw():
    sc = build_scene("straight", table=False)
    m, d = sc.model, sc.data
    cam = m.camera(EYE_CAMERA).id
    flip = np.diag([1.0, -1.0, -1.0])
    for neck in ((-30.0, 0.0, 30.0), (-30.0, 0.0, 0.0), (-20.0, 0.0, -20.0)):
        sc.set_posture(neck_deg=neck)
        pose = eye.left_eye_pose(neck_deg=neck)
        # within 5 mm of iKin's left eye (V2_5's head and iKin's v2 chain differ by 3 mm)
        assert np.linalg.norm(d.cam_xpos[cam] - pose[:3, 3]) < 0.005
        assert np.allclose(d.cam_xmat[cam].reshape(3, 3), pose[:3, :3] @ flip, atol=0.02)
    # neck yaw +30 turns the eye toward the robot's left (-y), 30 deg about the vertical
    sc.set_posture(neck_deg=(-30.0, 0.0, 0.0))
    ahead = -d.cam_xmat[cam].reshape(3, 3)[:, 2].copy()
    sc.set_posture(neck_deg=(-30.0, 0.0, 30.0))
    turned = -d.cam_xmat[cam].reshape(3, 3)[:, 2]
    # the optical axis is square to the neck's yaw axis: it turns by the full 30 deg
    assert math.degrees(math.acos(np.clip(ahead @ turned, -1, 1))) == pytest.approx(30.0, abs=0.5)
    assert turned[1] < ahead[1] - 0.4
    assert m.cam_fovy[cam] == pytest.approx(2 * math.degrees(math.atan(120 / 219.028)), abs=1e-3)


def test_moving_neck_yaw_moves_the_view():
    im = Imaginer("straight")
    view = view_plan("straight", "published", seed=0)[0]
    base = im.render(view)
    centre = im._centre()
    im.scene.set_posture(arm_deg=view.arm_deg, neck_deg=(-30.0, 0.0, 20.0))
    im.renderer.update_scene(im.scene.data, camera=im.camera)
    seg = im.renderer.render()
    moved = np.isin(seg[..., 0], im.geoms) & (seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM))
    im.close()

    def u(neck):  # the hand's centre projected by the pinhole eye [px]
        pose = eye.left_eye_pose(neck_deg=neck)
        p = pose[:3, :3].T @ (centre - pose[:3, 3])
        return eye.EYE_FX * p[0] / p[2]

    shift = np.nonzero(moved)[1].mean() - np.nonzero(base)[1].mean()
    # the head turned 10 deg back to the right: the hand moves left in the image, as far
    # as the projection through iKin's eye chain says
    expected = u((-30.0, 0.0, 20.0)) - u((-30.0, 0.0, 30.0))
    assert expected < -30
    assert shift == pytest.approx(expected, abs=5)


def test_gaze_puts_the_target_on_the_optical_axis():
    target = np.array([-0.37, -0.20, -0.13])
    g = gaze_at(target)
    pose = eye.left_eye_pose(neck_deg=g.neck_deg, eyes_deg=(g.tilt_deg, 0.0, 0.0))
    p = pose[:3, :3].T @ (target - pose[:3, 3])
    assert np.hypot(p[0], p[1]) / p[2] < 1e-3
    assert -40.0 <= g.neck_deg[0] <= 30.0 and -35.0 <= g.tilt_deg <= 15.0


def test_an_object_is_seen_where_the_eye_looks():
    im = Imaginer("wball")
    mask = im.render(view_plan("wball", 1, seed=0)[0])
    im.close()
    ys, xs = np.nonzero(mask)
    # the ball is on the optical axis: at the image centre (320x240), and about
    # fx * 6.5 cm / distance across
    assert abs(xs.mean() - 160) < 3 and abs(ys.mean() - 120) < 3
    assert 15 < xs.max() - xs.min() < 45


def test_disc_and_rectangle_of_known_size_give_the_hand_computed_descriptors():
    disc = np.zeros((240, 320), np.uint8)
    cv2.circle(disc, (160, 120), 40, 1, -1)
    d = features.describe(disc)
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
    r = features.describe(rect)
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
    disc = features.describe(seg[..., 0] == m.geom("disc").id)
    box = features.describe(seg[..., 0] == m.geom("box").id)
    assert disc["eccentricity"] == pytest.approx(1.0, abs=0.02)
    assert disc["circularity"] == pytest.approx(1.0, abs=0.05)
    assert disc["squareness"] == pytest.approx(math.pi / 4, abs=0.03)
    # 24 x 6 cm at 1 m through fy = 219: 52.6 x 13.1 px
    w, h = 0.24 * eye.EYE_FY, 0.06 * eye.EYE_FY
    assert box["squareness"] == pytest.approx(1.0, abs=0.03)
    assert box["circularity"] == pytest.approx(w * h / (math.pi * (w * w + h * h) / 4), rel=0.08)
    assert box["compactness"] == pytest.approx(4 * math.pi * w * h / (2 * (w + h)) ** 2, rel=0.08)


def test_same_seed_same_views_other_seed_other_order():
    a = view_plan("straight", 25, seed=3)
    assert a == view_plan("straight", 25, seed=3)
    assert [v.arm_deg for v in a[:15]] == [v.arm_deg for v in view_plan("straight", "published", 0)]
    assert [v.arm_deg for v in view_plan("straight", 25, seed=4)] != [v.arm_deg for v in a]
    objs = view_plan("pear", 5, seed=3)
    assert len({round(v.object_yaw, 6) for v in objs}) == 5
    x0, x1, y0, y1 = imagination.OBJECT_REGION
    assert all(x0 <= v.object_xy[0] <= x1 and y0 <= v.object_xy[1] <= y1 for v in objs)


def test_identical_masks_for_identical_seeds(tmp_path):
    one = imagine(["hook"], 3, seed=1, progress=False)
    two = imagine(["hook"], 3, seed=1, progress=False)
    assert one.rows == two.rows
    write_imagination(one, tmp_path / "a")
    write_imagination(two, tmp_path / "b")
    for i in range(3):
        assert (tmp_path / "a" / "hook" / f"{i:03d}.png").read_bytes() == (
            tmp_path / "b" / "hook" / f"{i:03d}.png"
        ).read_bytes()


def test_a_clipped_view_is_reported_not_described(tmp_path, monkeypatch):
    # a far-off neck: the eye looks away and only part of the hand is in the image
    monkeypatch.setattr(eye, "LOGGED_NECK_DEG", (-30.0, 0.0, -12.0))
    result = imagine(["straight"], 2, progress=False)
    assert result.rows == []
    assert {f[2] for f in result.failures} <= {"silhouette clipped by the image border",
                                               "empty silhouette (the shape is out of view)"}
    write_imagination(result, tmp_path)
    assert "straight" in (tmp_path / "view_errors.csv").read_text()


def test_bad_requests_are_refused():
    with pytest.raises(UnknownNameError, match="known shapes: straight, arched"):
        Imaginer("spoon")
    with pytest.raises(ConfigError, match="at least 1"):
        view_plan("pear", 0, seed=0)
    with pytest.raises(ConfigError, match="count or 'published'"):
        view_plan("pear", "some", seed=0)


def test_fidelity_views_table_counts_what_matches(run, capsys):
    from icub_aff_sim.cli import main

    out, _ = run
    assert main(["fidelity", "--views", str(out)]) == 0
    text = capsys.readouterr().out
    assert text.count("\n") == 1 + 50 + 2  # header, 10 shapes x 5 descriptors, counts
    hands = int(text.split("hands: ")[1].split(" of 15")[0])
    assert hands == 15  # measured: 15 of 15 hand means within 0.05 (README)
    assert "of which the 2017 campaign's tools and objects (stick, rake, hook, pear, ylego)" in text
    campaign = int(text.split("(stick, rake, hook, pear, ylego): ")[1].split(" of 25")[0])
    assert campaign >= 16  # measured: 16 of 25 at seed 0 and at the paper's seed 2017 (README)
    assert main(["fidelity", "--views", str(out / "nothing")]) == 2


def test_config_views_published_or_a_count():
    from icub_aff_sim.config import parse_config

    base = "[campaign]\nmanipulators=['straight']\nobjects=['pear']\nactions=['draw']\nrepetitions=1\n"
    assert parse_config("[imagination]\nviews = 'published'\n" + base).views == "published"
    assert parse_config("[imagination]\nviews = 5\n" + base).views == 5
    with pytest.raises(ConfigError, match='count or "published"'):
        parse_config("[imagination]\nviews = 'all'\n" + base)
    paper = Path(__file__).resolve().parents[2] / "experiments" / "paper.toml"
    assert parse_config(paper.read_text(), str(paper)).views == "published"


def _no_smoothing(monkeypatch):
    monkeypatch.setattr(imagination, "HAND_CLOSING_PX", dict.fromkeys(imagination.POSTURES, 0))
    monkeypatch.setattr(imagination, "HAND_OPENING_PX", dict.fromkeys(imagination.POSTURES, 0))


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
    limit = imagination.HAND_WRIST_CUT_M
    imaginer = Imaginer(shape)
    try:
        cut = imaginer.render(view)
        x = imaginer._hand_x()
        palm = _palm_pixels(imaginer)
        monkeypatch.setattr(imagination, "HAND_WRIST_CUT_M", 0.0)
        whole = imaginer.render(view)
    finally:
        imaginer.close()
    assert imagination.HAND_WRIST_CUT_M == 0.0 and cut.sum() > 0
    assert limit > 0 and imagination.HAND_WRIST_CUT_BODY == "l_hand_palm_link"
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
    assert set(imagination.HAND_CLOSING_PX) == set(imagination.POSTURES) == set(imagination.HAND_OPENING_PX)
    assert imagination.HAND_CLOSING_PX["straight"] > imagination.HAND_CLOSING_PX["bent"]
    mask = np.zeros((240, 320), bool)
    mask[80:160, 100:140] = True
    mask[80:160, 150:190] = True  # two blocks 10 px apart: a gap between two fingers
    mask[80:100, 140:150] = True  # joined at one end, so the gap is a notch of the contour
    out = {}
    for shape in ("straight", "bent"):
        imaginer = Imaginer(shape)
        try:
            assert imaginer.closing == imagination.HAND_CLOSING_PX[shape]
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


def test_the_ylego_looks_as_square_from_the_eye_as_the_real_one(run):
    from icub_aff_sim.analysis.fidelity import view_fidelity
    from icub_aff_sim.models import props

    out, _ = run
    rows = [r for r in view_fidelity(pq.read_table(out / "views.parquet")) if r.shape == "ylego"]
    # measured at seed 0: all five means within 0.1-0.8 published sd; the former 6.4 x
    # 3.2 cm footprint gave eccentricity 0.56 (1.2 sd) and compactness 0.71 (1.1 sd)
    assert [r.descriptor for r in rows if not r.within] == []
    # its 3 x 4 studs (a Duplo brick's 16 mm pitch) lie on its top face, as the trials' block's
    size = props.OBJECT_SPECS["ylego"].size
    studs = props.box_studs(size)
    assert len(studs) == 12 and len(props.box_studs((0.032, 0.016, 0.016))) == 8
    assert max(abs(x) for x, _ in studs) < size[0] and max(abs(y) for _, y in studs) < size[1]
    scene = build_scene("straight", "ylego", table=True)
    assert len(scene.object_geoms) == 13  # the body and its studs


def test_the_fist_hides_the_handle_of_a_held_tool(monkeypatch):
    view = next(v for v in view_plan("stick", "published", 0) if v.label == "over the table")
    seen = Imaginer("stick")
    monkeypatch.setattr(imagination, "TOOL_OCCLUDED_BY_ROBOT", False)
    bare = Imaginer("stick")
    try:
        behind, alone = seen.render(view), bare.render(view)
    finally:
        seen.close()
        bare.close()
    assert not (behind & ~alone).any()  # the robot only hides, it is never in the mask
    assert 0.02 * alone.sum() < (alone & ~behind).sum() < 0.5 * alone.sum()


def test_tool_views_are_held_over_the_table_or_up_toward_the_eye():
    plan = view_plan("stick", "published", 2017)
    assert plan == view_plan("stick", "published", 2017)
    over = [v for v in plan if v.label == "over the table"]
    toward = [v for v in plan if v.label == "toward the eye"]
    assert len(plan) == 13 and len(over) == round(13 * imagination.TOOL_OVER_TABLE_SHARE)
    assert len(toward) == 13 - len(over)
    assert all(v.effector_xyz is not None for v in over)
    poses = {tuple(map(float, p)) for p in imagination.TOOL_TOWARD_EYE_POSES}
    assert all(v.effector_xyz is None and v.arm_deg in poses for v in toward)
    assert len({v.arm_deg for v in toward}) == len(toward)  # no pose twice while the pool lasts
    other = view_plan("stick", "published", 2018)
    assert [v.label for v in other] != [v.label for v in plan] or [v.arm_deg for v in other] != [
        v.arm_deg for v in plan]
    # more views than poses: the poses come round again
    many = view_plan("rake", 80, 0)
    assert sum(v.label == "toward the eye" for v in many) == 80 - round(80 * imagination.TOOL_OVER_TABLE_SHARE)


def test_the_toward_eye_poses_point_each_tool_at_the_eye():
    """Every pose of the pool still meets the search's criteria (tools/tool_view_poses.py)
    with today's model, and a tool seen that way is foreshortened: squatter than over the table."""
    stick = build_scene("stick", None, table=False)
    for pose in imagination.TOOL_TOWARD_EYE_POSES:
        angle, near = imagination.tool_line_of_sight(stick, pose)
        assert angle <= imagination.TOOL_TOWARD_EYE_DEG + 0.1
        assert near >= imagination.TOOL_EYE_CLEARANCE_M - 1e-3
    # held over the table, the stick points across the view (the trials' orientation)
    angle, _ = imagination.tool_line_of_sight(stick, _over_table_arm())
    assert angle > 60.0
    imaginer = Imaginer("stick")
    try:
        plan = view_plan("stick", "published", 2017)
        ecc = {label: np.mean([rv.descriptors["eccentricity"] for rv in imaginer.views(plan)
                               if rv.label == label and rv.error is None])
               for label in ("over the table", "toward the eye")}
    finally:
        imaginer.close()
    # clear of the robot's body the arm brings the shaft no nearer than 19 deg to the eye:
    # 1:9 rather than 1:18 (eccentricity 0.109 against 0.055 at this seed)
    assert ecc["toward the eye"] > 1.5 * ecc["over the table"]


def _over_table_arm():
    imaginer = Imaginer("stick")
    try:
        view = next(v for v in view_plan("stick", "published", 2017) if v.label == "over the table")
        return imaginer.arm_deg(view)
    finally:
        imaginer.close()


def test_tool_in_robot_finds_a_tool_through_the_chest():
    """``tool_in_robot`` measures how deep a held tool reaches into the robot's own body:
    nothing over the table (the trials' pose), several cm when the arm holds the shaft up
    along the chest with its end at the chin (a pose the joint ranges allow)."""
    imaginer = Imaginer("hook")
    try:
        for view in view_plan("hook", "published", 0):
            if view.label == "over the table":
                imaginer.pose(view)
                assert imagination.tool_in_robot(imaginer.scene) == 0.0
        imaginer.pose(imagination.View(index=0, arm_deg=(-1.5, 30.8, 64.7, 103.7, -12, -5.6, -15.9)))
        assert imagination.tool_in_robot(imaginer.scene) > 0.02
    finally:
        imaginer.close()


def test_the_toward_eye_poses_hold_each_tool_clear_of_the_robot_and_whole_in_view(monkeypatch):
    """The pool's other geometric criteria (tools/tool_view_poses.py --clear-of-body):
    with the head gazing at it, no tool reaches into the robot's body and each is whole in
    the image, also where the body hides part of it."""
    seen = {t: Imaginer(t) for t in ("stick", "rake", "hook")}
    monkeypatch.setattr(imagination, "TOOL_OCCLUDED_BY_ROBOT", False)
    bare = {t: Imaginer(t) for t in seen}
    try:
        for pose in imagination.TOOL_TOWARD_EYE_POSES:
            view = imagination.View(index=0, arm_deg=pose, label="toward the eye")
            for tool, imaginer in seen.items():
                assert next(imaginer.views([view])).error is None
                assert imagination.tool_in_robot(imaginer.scene) == 0.0, (tool, pose)
                assert not features.touches_border(bare[tool].render(view)), (tool, pose)
    finally:
        for imaginer in (*seen.values(), *bare.values()):
            imaginer.close()
