"""The four actions as end-effector plans relative to the object, and the safety check.

Pure geometry (no MuJoCo): docs/reference.md section 3. Every action (1) goes to an initial
approach point 5 cm above the final approach point, (2) goes down to the final
approach point, (3) pauses 1 s, (4) performs the "roll" motion through the object,
(5) lifts off and returns home. Positions are root-frame [m], relative to the object's
reference point (sim/noise.py gives the centre of its footprint on the table plane, where
the robot's vision located objects).

With a tool the effector is the tool's working point (the stick's tip, the rake's
bar, the hook's bend). The stick and hook have no blade below their axis, so their
plans run ``TOOL_Z_SHIFT`` lower than the hand's, putting the tool's underside where
the hand's fingers pass; and the safety region moves out by the tool's reach.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..core.errors import UnsafeActionError
from ..core.names import Action
from ..models.catalog import ToolCatalog

#: How far the initial approach point lies above the final one [m].
APPROACH_LIFT = 0.05
#: Pause at the final approach point [s].
PAUSE = 1.0
#: Time to go from home to the initial approach point, and back [s].
TRANSIT_TIME = 1.0
#: Time to go down from the initial to the final approach point [s].
DESCENT_TIME = 0.6
#: Draw: Cartesian velocity along +x [m/s] and duration [s]; y shift of the left arm [m].
DRAW_SPEED = 0.10
DRAW_TIME = 2.5
DRAW_Y_SHIFT = -0.03
#: How far the draw really travels [m]. The robot was commanded 0.10 m/s for 2.5 s
#: (25 cm), but its effects (docs/reference.md section 8: the rake, which catches the object at
#: once, moved it ~10-11 cm) show that the arm covered about 13 cm before its Cartesian
#: controller ran out of reach near the body; the simulated target stops there too.
DRAW_TRAVEL = 0.13
#: With the bare hand the draw ends sooner, where the arm meets its reach near the body
#: [m]: calibrated so the arched and bent hands' draws (4-7 cm on the real robot) come
#: out alike; a tool keeps the hand 20 cm further out, so only DRAW_TRAVEL applies.
#: An x of the hand's end-effector (models/mounts.DH_FRAME_JOINT: iKin's, in the palm 4 cm
#: behind the fingers' base). -0.30 gives the curled hands' draws the smallest largest miss
#: of the real cells (0.6 real sd, paper seed), and the share of curled draws past the effect
#: bins' edge (+6 cm) that the sim-hand-trained transfer to the real tools hangs on:
#: docs/calibration/hands-effector.md.
DRAW_HAND_X_LIMIT = -0.30
#: Draw with a tool: the approach moves out by the head's extent toward the robot [m]
#: (the rake's bar, turned 30 deg off the y axis, reaches 2.5 cm closer than its centre).
TOOL_DRAW_CLEARANCE = {"stick": 0.0, "hook": 0.0, "rake": 0.035}
#: Vertical shift of the plan for tools without a blade below their axis [m].
TOOL_Z_SHIFT = {"stick": -0.015, "hook": -0.015, "rake": 0.0}


@dataclass(frozen=True)
class SafetyLimits:
    """Target limits the robot checks before acting (docs/reference.md section 3), root frame [m]."""

    x_min: float = -0.51
    x_max: float = -0.23
    z_min: float = -0.13
    tap_y_max: float = 0.10
    push_draw_x_min: float = -0.46
    push_draw_y_max: float = -0.12


HAND_SAFETY = SafetyLimits()
#: Tools reach about 0.2 m further out: the x limits move out by that much.
TOOL_SAFETY = SafetyLimits(x_min=-0.72, x_max=-0.30, z_min=-0.15, push_draw_x_min=-0.67)


@dataclass(frozen=True)
class Segment:
    """One piece of a plan: ``move`` to ``target`` in ``duration``, ``pause``, or ``velocity``."""

    kind: str
    duration: float  # [s]
    target: tuple[float, float, float] | None = None  # [m]
    velocity: tuple[float, float, float] | None = None  # [m/s]
    contact: bool = False  # the segment where the effect is made (touches are logged)
    x_stop: float | None = None  # velocity segments: stop at this x [m]


@dataclass(frozen=True)
class ActionPlan:
    action: Action
    manipulator: str
    final_approach: tuple[float, float, float]
    segments: tuple[Segment, ...]


def tool_offsets(manipulator_name: str, catalog: ToolCatalog | None = None) -> tuple[float, float]:
    """(z shift, draw clearance) [m] of a tool: the built-in ones' above, a generated
    tool's from its geometry (tool_family.check_tool, recorded in the run's family.csv)."""
    if manipulator_name in TOOL_Z_SHIFT:
        return TOOL_Z_SHIFT[manipulator_name], TOOL_DRAW_CLEARANCE[manipulator_name]
    tool = (catalog or ToolCatalog.builtin()).generated(manipulator_name)
    return tool.z_shift, tool.draw_clearance


def safety_limits(manipulator_name: str, catalog: ToolCatalog | None = None) -> SafetyLimits:
    is_tool = (catalog or ToolCatalog.builtin()).is_tool(manipulator_name)
    return TOOL_SAFETY if is_tool else HAND_SAFETY


def check_safe(action: Action, target, limits: SafetyLimits) -> None:
    """Raise UnsafeActionError when ``target`` [m] breaks the robot's safety limits."""
    x, y, z = (float(v) for v in target)
    problems = []
    if not limits.x_min <= x <= limits.x_max:
        problems.append(f"x={x:.3f} outside [{limits.x_min}, {limits.x_max}]")
    if z < limits.z_min:
        problems.append(f"z={z:.3f} below {limits.z_min}")
    if action in (Action.TAP_FROM_LEFT, Action.TAP_FROM_RIGHT):
        if y > limits.tap_y_max:
            problems.append(f"y={y:.3f} above {limits.tap_y_max} for a tap")
    else:
        if x < limits.push_draw_x_min:
            problems.append(f"x={x:.3f} below {limits.push_draw_x_min} for {action.label}")
        if y > limits.push_draw_y_max:
            problems.append(f"y={y:.3f} above {limits.push_draw_y_max} for {action.label}")
    if problems:
        raise UnsafeActionError(f"unsafe {action.label} target: " + "; ".join(problems))


def plan_action(
    action: Action | str,
    manipulator_name: str,
    object_centre,
    offset=(0.0, 0.0, 0.0),
    time_scale: float = 1.0,
    roll_extra: float = 0.0,
    catalog: ToolCatalog | None = None,
) -> ActionPlan:
    """The plan of ``action`` on an object centred at ``object_centre`` [m].

    Args:
        offset: noise added to the approach and roll points [m] (the real robot is noisy).
        time_scale: multiplies the roll's trajectory time (timing jitter).
        roll_extra: a tap's or push's roll ends this much further along its way [m], at
            the same speed (a held tool's carry-through, NoiseConfig.tool_roll_extra).
        catalog: the run's manipulators (default: the built-in ones).
    Raises:
        UnsafeActionError: the final approach point breaks the safety limits.
    """
    action = Action.parse(action)
    catalog = catalog or ToolCatalog.builtin()
    man = catalog.manipulator(manipulator_name)
    c = np.asarray(object_centre, dtype=float) + np.asarray(offset, dtype=float)
    z_shift, draw_clearance = tool_offsets(man.name, catalog) if man.is_tool else (0.0, 0.0)
    if man.is_tool:
        c = c + np.array([0.0, 0.0, z_shift])
    roll_velocity = None
    x_stop = None
    if action is Action.TAP_FROM_RIGHT:
        approach = c + (0.0, 0.05, 0.04)
        roll_end = c + (0.0, -(0.12 - 0.05), 0.04)
        roll_time = 0.7
    elif action is Action.TAP_FROM_LEFT:
        approach = c + (0.0, -0.05, 0.04)
        roll_end = c + (0.0, 0.12 - 0.05, 0.04)
        roll_time = 0.7
    elif action is Action.PUSH:
        approach = c + (0.08, 0.0, 0.04)
        roll_end = c + (-(0.12 - 0.08), 0.0, 0.04)
        roll_time = 0.9
    else:  # draw
        clearance = draw_clearance
        approach = c + (-0.03 - clearance, DRAW_Y_SHIFT, 0.03)
        roll_end = None
        roll_velocity = (DRAW_SPEED, 0.0, 0.0)
        roll_time = DRAW_TIME
        x_stop = float(approach[0] + DRAW_TRAVEL)
        if not man.is_tool:
            x_stop = min(x_stop, DRAW_HAND_X_LIMIT)
    check_safe(action, approach, safety_limits(man.name, catalog))
    above = approach + (0.0, 0.0, APPROACH_LIFT)
    segments = [
        Segment("move", TRANSIT_TIME, target=tuple(above)),
        Segment("move", DESCENT_TIME, target=tuple(approach)),
        Segment("pause", PAUSE),
    ]
    if roll_velocity is None:
        if roll_extra:
            # the carry-through runs at the roll's own speed: the robot commanded 12 cm in
            # 0.7 s (0.32 m/s at the peak), and a longer roll in the same time struck balls
            # half as fast again, which rolled off the table
            way = roll_end - approach
            length = float(np.linalg.norm(way))
            roll_end = roll_end + way / length * roll_extra
            roll_time = roll_time * (length + roll_extra) / length
        segments.append(Segment("move", roll_time * time_scale, target=tuple(roll_end), contact=True))
    else:
        segments.append(
            Segment("velocity", roll_time * time_scale, velocity=roll_velocity, contact=True,
                    x_stop=x_stop)
        )
    return ActionPlan(action, man.name, tuple(approach), tuple(segments))


def with_waypoint_errors(plan: ActionPlan, approach_error=(0.0, 0.0, 0.0),
                         roll_error=(0.0, 0.0, 0.0)) -> ActionPlan:
    """The plan as the Cartesian controller executes it, missing each waypoint [m].

    The robot checked safety on the commanded plan, so the errors come after the check.
    ``approach_error`` moves the approach point (and the point above it, which the arm
    reaches the same way); ``roll_error`` moves the end of the roll independently, which
    turns and stretches the roll. A velocity roll (draw) gets the same endpoint miss as a
    drift spread over its duration and a shifted stop.
    """
    a = np.asarray(approach_error, dtype=float)
    r = np.asarray(roll_error, dtype=float)
    if not a.any() and not r.any():
        return plan
    out = []
    for seg in plan.segments:
        if seg.kind == "move" and not seg.contact:
            seg = replace(seg, target=tuple(np.asarray(seg.target) + a))
        elif seg.kind == "move":
            seg = replace(seg, target=tuple(np.asarray(seg.target) + a + r))
        elif seg.kind == "velocity":
            drift = r / seg.duration
            seg = replace(seg, velocity=tuple(np.asarray(seg.velocity) + drift),
                          x_stop=None if seg.x_stop is None else seg.x_stop + a[0] + r[0])
        out.append(seg)
    return replace(plan, segments=tuple(out))
