"""Whether a trial's plan is within the arm's reach: the IK checks of its waypoints and a
tool's carry-through shortened to the end of the reach.

A plan is checked before it is executed, on the controller's kinematic reference (no
physics): a waypoint the IK cannot bring the effector to within tolerance makes the
trial ``unreachable``, not attempted.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..models.catalog import ToolCatalog
from .actions import ActionPlan
from .control import REACH_POSTURE_COST, CartesianController, TrackingError
from .noise import TrialNoise, trial_plan
from .spec import TrialSpec

#: How finely a tool's carry-through is shortened to the arm's reach [m]
#: (:func:`reachable_extension`: bisection of tool_roll_extra, 0.06 m in 5 halvings).
EXTENSION_RESOLUTION = 0.002


def unreachable_reason(point, err: TrackingError) -> str:
    return (f"IK cannot reach {np.round(point, 3).tolist()}: error {err.position * 100:.1f} cm, "
            f"{np.degrees(err.orientation):.0f} deg (tolerance 1 cm, 6 deg)")


def reach(ctl: CartesianController, point) -> TrackingError:
    """Settle the IK reference onto ``point`` [m] from where it stands: with the
    controller's own posture task, and where that misses once more from the same start
    with ``REACH_POSTURE_COST`` (a tenth of the posture task), the way the iCub's solver
    puts position before its rest posture. A point the first solve reaches keeps its
    configuration. Two misses: the error of the closer one (the pose the robot's
    controller converges to)."""
    start = ctl.configuration.q.copy()
    err = ctl.settle(point)
    if err.reached:
        return err
    ctl.configuration.update(start)
    second = ctl.settle(point, posture_cost=REACH_POSTURE_COST)
    return second if second.reached or second.position < err.position else err


def waypoints(plan: ActionPlan) -> list:
    """The plan's move targets, in order."""
    return [seg.target for seg in plan.segments if seg.target is not None]


def first_unreachable(ctl: CartesianController, points) -> str:
    """'' when the IK settles onto each of ``points`` in turn, else the reason."""
    for point in points:
        err = reach(ctl, point)
        if not err.reached:
            return unreachable_reason(point, err)
    return ""


def check_reach(ctl: CartesianController, plan: ActionPlan) -> str:
    """'' when every waypoint of the plan is reachable, else the reason."""
    return first_unreachable(ctl, waypoints(plan))


def reachable_extension(ctl: CartesianController, spec: TrialSpec, drawn: TrialNoise,
                        plan: ActionPlan, unreachable: str,
                        catalog: ToolCatalog | None = None) -> tuple[ActionPlan, str, str]:
    """A tool's tap or push whose carry-through (``drawn.roll_extra``) takes the end of
    the roll out of the arm's reach: the carry-through stops at the furthest point
    along the roll the IK still reaches (bisection to EXTENSION_RESOLUTION, each end
    settled from the approach configuration, as :func:`check_reach` settles it), the
    way the arm's momentum ends where the arm does. Returns (plan, unreachable reason,
    note): the nominal plan (no carry-through) unreachable gives that plan's reason
    and the trial is not attempted; else the shortened plan, "" and a note for the
    row's reason. A plan the carry-through does not change (a draw) keeps ``plan``
    and ``unreachable``."""
    nominal = trial_plan(spec, replace(drawn, roll_extra=0.0), catalog)
    if nominal == plan:
        return plan, unreachable, ""
    # the roll's end is the last waypoint, the carry-through moves nothing else
    if reason := first_unreachable(ctl, waypoints(nominal)[:-1]):
        return nominal, reason, ""
    q = ctl.configuration.q.copy()

    def roll_end(extra: float) -> tuple[ActionPlan, tuple, object]:
        ctl.configuration.update(q)
        p = nominal if extra == 0.0 else trial_plan(spec, replace(drawn, roll_extra=extra), catalog)
        end = p.segments[-1].target
        return p, end, reach(ctl, end)

    best, end, err = roll_end(0.0)
    if not err.reached:
        return nominal, unreachable_reason(end, err), ""
    lo, hi = 0.0, drawn.roll_extra
    while hi - lo > EXTENSION_RESOLUTION:
        mid = 0.5 * (lo + hi)
        p, _, err = roll_end(mid)
        if err.reached:
            lo, best = mid, p
        else:
            hi = mid
    return best, "", (f"roll carry-through shortened to {lo * 100:.1f} of "
                      f"{drawn.roll_extra * 100:.1f} cm (the end of the arm's reach)")
