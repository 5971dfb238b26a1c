"""The reach checks: a plan's waypoints within the arm's reach, and a tool's
carry-through shortened to the end of it."""

from pathlib import Path

from icub_aff_sim.config import load_config
from icub_aff_sim.models.postures import ARM_HOME_DEG
from icub_aff_sim.sim.control import CartesianController
from icub_aff_sim.sim.noise import draw_noise, trial_plan
from icub_aff_sim.sim.reach import check_reach, reach
from icub_aff_sim.sim.scene import TABLE_Z, build_scene
from icub_aff_sim.sim.spec import TrialSpec
from icub_aff_sim.sim.trial import TrialRunner


def test_reach_check_puts_position_before_the_rest_posture():
    """A target at the robot's far left (straight ylego tapFromLeft 003's approach, paper
    seed) that the controller's own posture cost misses by 1.3 cm is within reach once
    the posture stops holding the arm back (reach.reach); a point out of the arm's
    reach stays out of it."""
    scene = build_scene("straight", None)
    scene.set_posture(arm_deg=ARM_HOME_DEG)
    ctl = CartesianController(scene)
    target = [-0.42, -0.296, -0.12]
    ctl.reset()
    own = ctl.settle(target)
    assert not own.reached and 0.011 < own.position < 0.016
    ctl.reset()
    assert reach(ctl, target).reached
    ctl.reset()
    far = reach(ctl, [-0.95, -0.20, TABLE_Z + 0.05])
    assert not far.reached and far.position > 0.2


def test_a_carry_through_out_of_reach_is_shortened_not_refused():
    """A tool's tap whose carry-through (tool_roll_extra) ends out of the arm's
    reach runs with the carry-through cut to the furthest reachable point (said in the
    reason); the effect is the tap's. Without the carry-through it is the same plan up
    to the roll's end, which the IK reaches."""
    noise = load_config(Path(__file__).parents[2] / "experiments" / "paper.toml").noise
    # a placement of the paper campaign (hook-ylego-tapFromRight-009) that was unreachable
    s = TrialSpec("hook-ylego-tapFromRight-009", "hook", "ylego", "tapFromRight", 9, 9102771093275420362)
    runner = TrialRunner(noise)
    drawn = draw_noise(s, noise)
    scene, ctl, _ = runner.scene("hook", "ylego")
    ctl.reset()
    assert "IK cannot reach" in check_reach(ctl, trial_plan(s, drawn))  # the full 6 cm
    result = runner.run(s)
    assert result.status == "ok", result.reason
    assert result.reason.startswith("roll carry-through shortened to "), result.reason
    kept = float(result.reason.split("shortened to ")[1].split(" of")[0])
    assert 0.0 < kept < 6.0
    assert result.touched and result.effect[1] < -0.005  # to the robot's left, as a tap from the right
    assert result.row() == TrialRunner(noise).run(s).row()  # deterministic
