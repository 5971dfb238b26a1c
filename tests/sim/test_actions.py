"""Action plans: approach points, roll motions and safety, as pure geometry."""

import numpy as np
import pytest

from icub_aff_sim.core.errors import UnknownNameError, UnsafeActionError
from icub_aff_sim.core.names import Action
from icub_aff_sim.sim.actions import (
    APPROACH_LIFT,
    DRAW_HAND_X_LIMIT,
    DRAW_TRAVEL,
    HAND_SAFETY,
    TOOL_SAFETY,
    check_safe,
    plan_action,
)

OBJ = np.array([-0.36, -0.20, -0.16])


@pytest.mark.parametrize(
    "action, approach, roll_end, roll_time",
    [
        ("tapFromRight", (0, 0.05, 0.04), (0, -0.07, 0.04), 0.7),
        ("tapFromLeft", (0, -0.05, 0.04), (0, 0.07, 0.04), 0.7),
        ("push", (0.08, 0, 0.04), (-0.04, 0, 0.04), 0.9),
    ],
)
def test_hand_plans_follow_the_robot_code(action, approach, roll_end, roll_time):
    plan = plan_action(action, "straight", OBJ)
    assert plan.final_approach == pytest.approx(OBJ + approach)
    above, down, pause, roll = plan.segments
    assert above.target == pytest.approx(OBJ + approach + (0, 0, APPROACH_LIFT))
    assert down.target == pytest.approx(OBJ + approach)
    assert pause.kind == "pause" and pause.duration == 1.0
    assert roll.contact and roll.target == pytest.approx(OBJ + roll_end)
    assert roll.duration == pytest.approx(roll_time)


def test_draw_pulls_toward_the_robot_and_stops_at_the_reach():
    plan = plan_action(Action.DRAW, "bent", OBJ, time_scale=1.1)
    assert plan.final_approach == pytest.approx(OBJ + (-0.03, -0.03, 0.03))
    roll = plan.segments[-1]
    assert roll.kind == "velocity" and roll.velocity == (0.10, 0.0, 0.0)
    assert roll.duration == pytest.approx(2.5 * 1.1)
    assert roll.x_stop == pytest.approx(min(OBJ[0] - 0.03 + DRAW_TRAVEL, DRAW_HAND_X_LIMIT))
    rake = plan_action("draw", "rake", OBJ + (-0.12, 0, 0))
    # the rake's approach clears its bar: further out than the hand's
    assert rake.final_approach[0] < OBJ[0] - 0.12 - 0.03
    assert rake.segments[-1].x_stop == pytest.approx(rake.final_approach[0] + DRAW_TRAVEL)


def test_offsets_and_timing_jitter_move_the_plan():
    a = plan_action("push", "arched", OBJ, offset=(0.004, -0.003, 0.0), time_scale=0.9)
    assert a.final_approach == pytest.approx(OBJ + (0.084, -0.003, 0.04))
    assert a.segments[-1].duration == pytest.approx(0.81)


@pytest.mark.parametrize(
    "action, target, message",
    [
        ("push", (-0.20, -0.2, -0.12), "x=-0.200 outside [-0.51, -0.23]"),
        ("draw", (-0.48, -0.2, -0.13), "x=-0.480 below -0.46 for draw"),
        ("push", (-0.35, -0.05, -0.12), "y=-0.050 above -0.12 for push"),
        ("tapFromLeft", (-0.35, 0.15, -0.12), "y=0.150 above 0.1 for a tap"),
        ("tapFromRight", (-0.35, -0.2, -0.14), "z=-0.140 below -0.13"),
    ],
)
def test_unsafe_targets_are_refused(action, target, message):
    with pytest.raises(UnsafeActionError, match=message.replace("[", r"\[").replace("]", r"\]")):
        check_safe(Action.parse(action), target, HAND_SAFETY)


def test_tools_reach_further_and_lower():
    check_safe(Action.PUSH, (-0.60, -0.2, -0.145), TOOL_SAFETY)  # no error
    with pytest.raises(UnsafeActionError):
        check_safe(Action.PUSH, (-0.60, -0.2, -0.145), HAND_SAFETY)
    with pytest.raises(UnsafeActionError):
        plan_action("push", "straight", (-0.70, -0.2, -0.16))


def test_unknown_action_and_manipulator():
    with pytest.raises(UnknownNameError, match="known actions: tapFromRight, tapFromLeft, draw, push"):
        plan_action("poke", "straight", OBJ)
    with pytest.raises(UnknownNameError, match="known manipulators"):
        plan_action("push", "fork", OBJ)
