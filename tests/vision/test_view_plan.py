"""The view plan: the published hand views, the tool poses over the table and toward the eye, the objects' places."""

import os
from pathlib import Path

import numpy as np
import pytest

from icub_aff_sim.core.errors import ConfigError, UnknownNameError
from icub_aff_sim.models.postures import ARM_HOME_DEG, ARM_JOINTS
from icub_aff_sim.sim.scene import build_scene
from icub_aff_sim.vision import features, silhouette
from icub_aff_sim.vision.silhouette import Imaginer
from icub_aff_sim.vision.view_plan import (
    OBJECT_REGION,
    PUBLISHED_VIEWS,
    TOOL_EYE_CLEARANCE_M,
    TOOL_OVER_TABLE_SHARE,
    TOOL_TOWARD_EYE_DEG,
    TOOL_TOWARD_EYE_POSES,
    View,
    tool_in_robot,
    tool_line_of_sight,
    view_plan,
)

_REAL = os.environ.get("ICUB_AFF_SIM_REAL_DATA") or str(
    Path(__file__).resolve().parents[2].parent / "shared" / "datasets" / "hand-posture-affordances")
HANDS_CSV = Path(_REAL) / "hands_2017-03-27_145111.csv"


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


def test_same_seed_same_views_other_seed_other_order():
    a = view_plan("straight", 25, seed=3)
    assert a == view_plan("straight", 25, seed=3)
    assert [v.arm_deg for v in a[:15]] == [v.arm_deg for v in view_plan("straight", "published", 0)]
    assert [v.arm_deg for v in view_plan("straight", 25, seed=4)] != [v.arm_deg for v in a]
    objs = view_plan("pear", 5, seed=3)
    assert len({round(v.object_yaw, 6) for v in objs}) == 5
    x0, x1, y0, y1 = OBJECT_REGION
    assert all(x0 <= v.object_xy[0] <= x1 and y0 <= v.object_xy[1] <= y1 for v in objs)


def test_bad_requests_are_refused():
    with pytest.raises(UnknownNameError, match="known shapes: straight, arched"):
        Imaginer("spoon")
    with pytest.raises(ConfigError, match="at least 1"):
        view_plan("pear", 0, seed=0)
    with pytest.raises(ConfigError, match="count or 'published'"):
        view_plan("pear", "some", seed=0)


def test_config_views_published_or_a_count():
    from icub_aff_sim.config import parse_config

    base = "[campaign]\nmanipulators=['straight']\nobjects=['pear']\nactions=['draw']\nrepetitions=1\n"
    assert parse_config("[imagination]\nviews = 'published'\n" + base).views == "published"
    assert parse_config("[imagination]\nviews = 5\n" + base).views == 5
    with pytest.raises(ConfigError, match='count or "published"'):
        parse_config("[imagination]\nviews = 'all'\n" + base)
    paper = Path(__file__).resolve().parents[2] / "experiments" / "paper.toml"
    assert parse_config(paper.read_text(), str(paper)).views == "published"


def test_tool_views_are_held_over_the_table_or_up_toward_the_eye():
    plan = view_plan("stick", "published", 2017)
    assert plan == view_plan("stick", "published", 2017)
    over = [v for v in plan if v.label == "over the table"]
    toward = [v for v in plan if v.label == "toward the eye"]
    assert len(plan) == 13 and len(over) == round(13 * TOOL_OVER_TABLE_SHARE)
    assert len(toward) == 13 - len(over)
    assert all(v.effector_xyz is not None for v in over)
    poses = {tuple(map(float, p)) for p in TOOL_TOWARD_EYE_POSES}
    assert all(v.effector_xyz is None and v.arm_deg in poses for v in toward)
    assert len({v.arm_deg for v in toward}) == len(toward)  # no pose twice while the pool lasts
    other = view_plan("stick", "published", 2018)
    assert [v.label for v in other] != [v.label for v in plan] or [v.arm_deg for v in other] != [
        v.arm_deg for v in plan]
    # more views than poses: the poses come round again
    many = view_plan("rake", 80, 0)
    assert sum(v.label == "toward the eye" for v in many) == 80 - round(80 * TOOL_OVER_TABLE_SHARE)


def test_the_toward_eye_poses_point_each_tool_at_the_eye():
    """Every pose of the pool still meets the search's criteria (tools/tool_view_poses.py)
    with the model as it is, and a tool seen that way is foreshortened: squatter than over the table."""
    stick = build_scene("stick", None, table=False)
    for pose in TOOL_TOWARD_EYE_POSES:
        angle, near = tool_line_of_sight(stick, pose)
        assert angle <= TOOL_TOWARD_EYE_DEG + 0.1
        assert near >= TOOL_EYE_CLEARANCE_M - 1e-3
    # held over the table, the stick points across the view (the trials' orientation)
    angle, _ = tool_line_of_sight(stick, _over_table_arm())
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
                assert tool_in_robot(imaginer.scene) == 0.0
        imaginer.pose(View(index=0, arm_deg=(-1.5, 30.8, 64.7, 103.7, -12, -5.6, -15.9)))
        assert tool_in_robot(imaginer.scene) > 0.02
    finally:
        imaginer.close()


def test_the_toward_eye_poses_hold_each_tool_clear_of_the_robot_and_whole_in_view(monkeypatch):
    """The pool's other geometric criteria (tools/tool_view_poses.py --clear-of-body):
    with the head gazing at it, no tool reaches into the robot's body and each is whole in
    the image, also where the body hides part of it."""
    seen = {t: Imaginer(t) for t in ("stick", "rake", "hook")}
    monkeypatch.setattr(silhouette, "TOOL_OCCLUDED_BY_ROBOT", False)
    bare = {t: Imaginer(t) for t in seen}
    try:
        for pose in TOOL_TOWARD_EYE_POSES:
            view = View(index=0, arm_deg=pose, label="toward the eye")
            for tool, imaginer in seen.items():
                assert next(imaginer.views([view])).error is None
                assert tool_in_robot(imaginer.scene) == 0.0, (tool, pose)
                assert not features.touches_border(bare[tool].render(view)), (tool, pose)
    finally:
        for imaginer in (*seen.values(), *bare.values()):
            imaginer.close()
