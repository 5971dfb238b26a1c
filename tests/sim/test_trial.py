"""Trials in the physics: effect directions, statuses, and seeds that decide everything."""

import math

import numpy as np
import pytest

from icub_aff_sim.config import NoiseConfig
from icub_aff_sim.sim.control import CartesianController
from icub_aff_sim.sim.scene import TABLE_Y, TABLE_Z, build_scene
from icub_aff_sim.sim.spec import TrialSpec
from icub_aff_sim.sim.trial import TrialRunner


@pytest.fixture(scope="module")
def runner():
    # the directions are the actions' geometry: without the robot's noise (its spread is
    # tests/test_noise.py's), so that one trial per case can say
    return TrialRunner(NoiseConfig().without_robot_noise())


def spec(man, obj, action, seed=11, rep=0):
    return TrialSpec(f"{man}-{obj}-{action}-{rep:03d}", man, obj, action, rep, seed)


@pytest.mark.parametrize(
    "man, action, axis, low, high",
    [
        ("straight", "tapFromRight", 1, -0.16, -0.05),  # to the robot's left
        ("straight", "tapFromLeft", 1, 0.05, 0.16),  # to its right
        ("straight", "push", 0, -0.16, -0.05),  # away from the robot
        ("straight", "draw", 0, -0.015, 0.015),  # straight fingers do not draw
        ("bent", "draw", 0, 0.025, 0.14),  # bent fingers draw it toward the robot
        ("rake", "draw", 0, 0.07, 0.16),  # the rake draws further
    ],
)
def test_effect_directions(runner, man, action, axis, low, high):
    if action == "draw" and man in ("straight", "bent"):
        # a hand's draw: the median of 5 placements. The draw's palm passes 3 cm beside
        # the object's centre, and the brick's half-diagonal is 4 cm: at some yaws the
        # palm comes down on its corner and knocks it sideways (seed 11: straight dx
        # -1.9, bent -0.6 cm with dy +6/+7), as the campaigns' spread of the draws says
        results = [runner.run(spec(man, "ylego", action, seed=s)) for s in range(11, 16)]
        assert all(r.status == "ok" for r in results), [r.reason for r in results]
        effect = float(np.median([r.effect[axis] for r in results]))
        assert low < effect < high, [r.effect for r in results]
        assert man == "straight" or all(r.touched for r in results)
        return
    result = runner.run(spec(man, "ylego", action))
    assert result.status == "ok", result.reason
    assert low < result.effect[axis] < high, result.effect
    if action != "draw" or man != "straight":
        assert result.touched


@pytest.mark.parametrize("man", ["arched", "bent"])
def test_curled_hands_act_from_ikins_end_effector(runner, man):
    # The plans move iKin's end-effector, in the palm 4 cm behind the fingers' base, as
    # the robot's controller does. From the fingers' base, the curled fingers pass
    # behind the object's centre: a push moves the pear 8.6 cm and a tap from the left
    # moves the ylego away from the robot (dx -2.1/-2.2 cm, seed 11;
    # docs/calibration/hands-effector.md); on the robot
    # curled pushes went 9.5-13.7 cm and those taps +0.8/+1.2 cm toward it.
    push = runner.run(spec(man, "pear", "push"))
    assert push.status == "ok", push.reason
    assert push.effect[0] < -0.10, push.effect  # 12.4 cm (both hands)
    tap = runner.run(spec(man, "ylego", "tapFromLeft"))
    assert tap.status == "ok", tap.reason
    assert tap.effect[0] > 0.005 and tap.effect[1] > 0.05, tap.effect  # dx +1.9/+2.1 cm


def test_a_trial_depends_on_its_seed_alone(runner):
    a = runner.run(spec("arched", "pear", "tapFromLeft", seed=5)).row()
    runner.run(spec("arched", "pear", "push", seed=6))  # the scene is reused in between
    b = runner.run(spec("arched", "pear", "tapFromLeft", seed=5)).row()
    fresh = TrialRunner(runner.noise).run(spec("arched", "pear", "tapFromLeft", seed=5)).row()
    assert a == b == fresh
    c = runner.run(spec("arched", "pear", "tapFromLeft", seed=8)).row()
    assert c["init_x"] != a["init_x"]


def test_unsafe_plans_are_recorded_not_attempted():
    # no vision error: the plan is made from where the object is (the check is on the plan)
    far = TrialRunner(NoiseConfig(hand_region=(-0.60, -0.58, -0.20, -0.18), vision_sd=(0.0, 0.0),
                                  vision_lateral_sd=(0.0, 0.0)))
    result = far.run(spec("straight", "pear", "push"))
    assert result.status == "unsafe"
    assert "outside [-0.51, -0.23]" in result.reason
    assert result.sim_time == 0.0 and math.isfinite(result.row()["init_x"])
    assert result.mass > 0 and result.friction > 0


def test_instability_is_detected():
    scene = build_scene("straight", "pear")
    assert TrialRunner.instability(scene) is None
    scene.place_object(-0.35, TABLE_Y[0] - 0.05)  # 5 cm past the table's left edge
    assert "left the table" in TrialRunner.instability(scene)
    scene.place_object(-0.35, -0.20)
    scene.data.qvel[0] = np.nan
    assert TrialRunner.instability(scene) == "NaN in the simulation state"


def test_unreachable_targets_are_recorded_not_attempted():
    far = TrialRunner(NoiseConfig(tool_region=(-0.72, -0.71, -0.40, -0.39), offset_sd=0.0))
    result = far.run(spec("stick", "pear", "tapFromLeft"))
    assert result.status == "unreachable", result.reason
    assert "IK cannot reach" in result.reason and result.sim_time == 0.0


def test_controller_reaches_a_table_target_and_reports_an_unreachable_one():
    scene = build_scene("straight", None)
    ctl = CartesianController(scene)
    target = np.array([-0.36, -0.20, TABLE_Z + 0.08])
    ctl.move_to(target, 1.0)
    ctl.hold(0.5)
    assert np.linalg.norm(ctl.actual_effector_position() - target) < 0.015
    assert ctl.tracking_error(target).reached
    ctl.reset()
    err = ctl.settle([-0.95, -0.20, TABLE_Z + 0.05])
    assert not err.reached and err.position > 0.2


def test_an_unreachable_plan_without_the_carry_through_stays_unreachable():
    """The carry-through is shortened, never the plan: a roll whose nominal end is out of
    reach is not attempted, with that end's reason."""
    from dataclasses import replace as dc_replace

    base = NoiseConfig(tool_region=(-0.72, -0.71, -0.40, -0.39), offset_sd=0.0)
    for noise in (base, dc_replace(base, tool_roll_extra=0.0)):
        result = TrialRunner(noise).run(spec("stick", "pear", "tapFromLeft"))
        assert result.status == "unreachable", result.reason
        assert "IK cannot reach" in result.reason and result.sim_time == 0.0


def test_a_trials_object_mass_and_grasp_remake_the_constants_mujoco_derives_from_them():
    """The bodies' inverse weights (the contacts' regularisation) follow the trial's
    object mass and grasp, as if the scene had been compiled with them; a nominal trial
    gets the compiler's own, bit for bit."""
    from dataclasses import replace

    from icub_aff_sim.sim.noise import Grasp, draw_noise

    runner = TrialRunner(NoiseConfig())
    s = spec("hook", "pear", "draw")
    scene, _, nominal = runner.scene("hook", "pear")
    m, body = scene.model, nominal["body"]
    compiled = m.body_invweight0.copy()
    drawn = replace(draw_noise(s, runner.noise), mass_scale=1.2, grasp=Grasp(slide=0.04, yaw=0.1))
    runner.set_up(s, drawn)
    # the object's translation: its inverse mass
    assert m.body_invweight0[body, 0] == pytest.approx(compiled[body, 0] / 1.2, rel=1e-3)
    tool = nominal["tool_pose"]["body"]
    assert m.body_invweight0[tool, 1] != compiled[tool, 1]  # the tool slid out: its lever grew
    runner.set_up(s, replace(drawn, mass_scale=1.0, grasp=Grasp()))
    np.testing.assert_array_equal(m.body_invweight0, compiled)
