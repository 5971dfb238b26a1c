"""One trial: reset to home, place the object, settle, act, return, settle, measure.

A trial's randomness comes only from its own seed (a ``numpy.random.Generator`` made
from it): object placement and yaw, small offsets of the motion, timing jitter,
friction and mass. Whatever goes wrong is a status with a reason, never an exception:
``ok``, ``unsafe`` (the plan breaks the safety limits, not attempted), ``unreachable``
(the IK cannot bring the effector within tolerance of a waypoint, not attempted),
``unstable`` (NaN, a MuJoCo warning, the object left the table, or it moved in a way
no hand could move it: faster than MAX_OBJECT_SPEED, or a jump between two control
periods), ``error`` (anything else, with its message). MuJoCo's own warnings go into
the trial's reason, not onto the terminal. A trial that did not run to its end records
NaN final position and effect (never a "no effect" of 0).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass

import mink
import mujoco
import numpy as np

from .actions import ActionPlan, plan_action
from .config import NoiseConfig
from .control import CONTROL_DT, HAND_ROTATION, CartesianController, tool_rotation
from .errors import IcubAffSimError, UnsafeActionError
from .postures import ARM_HOME_DEG
from .scene import TABLE_X, TABLE_Y, TABLE_Z, Scene, build_scene
from .vocabulary import Action, manipulator

#: Settling time after placing the object and after returning home [s].
SETTLE_TIME = 0.3
#: Height of the object point the plans are relative to, above the table [m]. The robot
#: located objects on the table plane; REFERENCE section 1 derives the table height from
#: exactly that (safety floor z >= -0.13 m = table + the 4 cm approach offset).
OBJECT_REFERENCE_HEIGHT = 0.0
#: Fastest the object may move [m/s]: a hand moving at the iCub's speeds gives it well
#: under 1.5 m/s (the widest soak's fastest ok trial: 1.2 m/s); more is a physics glitch.
MAX_OBJECT_SPEED = 3.0
#: Farthest the object may move between two control periods [m] (a jump, at that speed).
MAX_OBJECT_STEP = MAX_OBJECT_SPEED * CONTROL_DT


@dataclass(frozen=True)
class TrialSpec:
    trial_id: str
    manipulator: str
    object: str
    action: str
    repetition: int
    seed: int


@dataclass
class TrialResult:
    spec: TrialSpec
    status: str
    reason: str = ""
    init: tuple[float, float] = (float("nan"), float("nan"))
    final: tuple[float, float] = (float("nan"), float("nan"))
    touched: bool = False
    object_yaw: float = float("nan")
    friction: float = float("nan")
    mass: float = float("nan")
    sim_time: float = 0.0

    @property
    def effect(self) -> tuple[float, float]:
        return (self.final[0] - self.init[0], self.final[1] - self.init[1])

    def row(self) -> dict:
        """One row of the trials table (dataset.TRIAL_SCHEMA)."""
        dx, dy = self.effect
        return {
            **asdict(self.spec),
            "status": self.status,
            "reason": self.reason,
            "init_x": self.init[0], "init_y": self.init[1],
            "final_x": self.final[0], "final_y": self.final[1],
            "dx": dx, "dy": dy,
            "touched": bool(self.touched),
            "object_yaw": self.object_yaw,
            "friction": self.friction,
            "mass": self.mass,
            "sim_time": self.sim_time,
        }


#: The phases a trial's observer is told of, in order (REFERENCE section 3): settle
#: (object placed, arm at home; again at the end), approach (to the initial and final
#: approach points), pause, roll (the motion through the object), return (lift, home).
PHASES: tuple[str, ...] = ("settle", "approach", "pause", "roll", "return")
#: ``observer(phase, scene)``: see :meth:`TrialRunner.run`.
Observer = Callable[[str, Scene], None]


def segment_phase(seg) -> str:
    """The phase of one segment of an action plan."""
    return "roll" if seg.contact else "pause" if seg.kind == "pause" else "approach"


class TrialRunner:
    """Runs trials, reusing one compiled scene per (manipulator, object) in this process."""

    def __init__(self, noise: NoiseConfig | None = None):
        self.noise = noise or NoiseConfig()
        self._scenes: dict[tuple[str, str], tuple[Scene, CartesianController, dict]] = {}
        # per scene: its controller and the object's nominal parameters and geoms

    def _scene(self, man: str, obj: str):
        key = (man, obj)
        if key not in self._scenes:
            scene = build_scene(man, obj)
            rot = tool_rotation() if manipulator(man).is_tool else HAND_ROTATION
            ctl = CartesianController(scene, rotation=rot)
            m = scene.model
            body = int(m.geom_bodyid[scene.object_geoms[0]])  # the object's own body
            nominal = {
                "friction": m.geom_friction[scene.object_geoms].copy(),
                "mass": float(m.body_mass[body]),
                "inertia": m.body_inertia[body].copy(),
                "body": body,
                # geoms whose contact with the object counts as a touch
                "toucher_geoms": set(scene.tool_geoms.tolist() if manipulator(man).is_tool
                                     else self._hand_collision(scene)),
                "object_geoms": set(scene.object_geoms.tolist()),
            }
            self._scenes[key] = (scene, ctl, nominal)
        return self._scenes[key]

    def run(self, spec: TrialSpec, observer: Observer | None = None) -> TrialResult:
        """Run one trial; ``observer(phase, scene)``, when given, is called after every
        control period (25 Hz of simulated time) with the phase's name (PHASES). It must
        only read the scene: the trial's numbers are the same with or without it."""
        # MuJoCo's warnings (dm_control logs them through absl, onto the terminal) are
        # this trial's: they go into its reason
        warnings: list[str] = []
        previous = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(warnings.append)
        try:
            result = self._run(spec, observer)
        except IcubAffSimError as exc:
            result = TrialResult(spec, "error", str(exc))
        except mink.MinkError as exc:
            result = TrialResult(spec, "unreachable", f"IK failed: {exc}")
        except (mujoco.FatalError, ValueError, FloatingPointError) as exc:
            result = TrialResult(spec, "error", f"{type(exc).__name__}: {exc}")
        finally:
            mujoco.set_mju_user_warning(previous)
        if warnings:
            said = "MuJoCo: " + " | ".join(dict.fromkeys(w.strip() for w in warnings))
            if result.status == "ok":
                result.status, result.reason = "unstable", said
                result.final = (float("nan"), float("nan"))
            else:
                result.reason = f"{result.reason}; {said}" if result.reason else said
        return result

    def _run(self, spec: TrialSpec, observer: Observer | None = None) -> TrialResult:
        rng = np.random.default_rng(spec.seed)
        noise = self.noise
        man = manipulator(spec.manipulator)
        action = Action.parse(spec.action)
        scene, ctl, nominal = self._scene(spec.manipulator, spec.object)
        m, d = scene.model, scene.data

        # draws, always in the same order so a trial's numbers depend on its seed alone
        region = noise.tool_region if man.is_tool else noise.hand_region
        x = rng.uniform(region[0], region[1])
        y = rng.uniform(region[2], region[3])
        yaw = rng.uniform(0, 2 * np.pi) if noise.yaw else 0.0
        offset = np.zeros(3)
        if noise.offset_sd > 0:  # horizontal only: the plans already touch the safety floor
            offset[:2] = rng.normal(0.0, noise.offset_sd, 2)
        time_scale = rng.uniform(1 - noise.timing_jitter, 1 + noise.timing_jitter)
        f_scale = rng.uniform(*noise.friction_range)
        m_scale = rng.uniform(*noise.mass_range)

        mujoco.mj_resetData(m, d)
        m.geom_friction[scene.object_geoms] = nominal["friction"] * np.array([f_scale, 1.0, 1.0])
        m.body_mass[nominal["body"]] = nominal["mass"] * m_scale
        m.body_inertia[nominal["body"]] = nominal["inertia"] * m_scale
        scene.set_posture(arm_deg=ARM_HOME_DEG)
        scene.place_object(x, y, yaw)
        result = TrialResult(spec, "ok", object_yaw=float(yaw), friction=float(m.geom_friction[scene.object_geoms[0], 0]),
                             mass=float(m.body_mass[nominal["body"]]))

        centre = np.array([x, y, TABLE_Z + OBJECT_REFERENCE_HEIGHT])
        try:
            plan = plan_action(action, spec.manipulator, centre, offset=offset, time_scale=time_scale)
        except UnsafeActionError as exc:
            result.status, result.reason = "unsafe", str(exc)
            result.init = (float(x), float(y))  # placed there; never acted: final stays NaN
            return result

        ctl.reset()
        unreachable = self._check_reach(ctl, plan)
        ctl.reset()
        if unreachable:
            result.status, result.reason = "unreachable", unreachable
            result.init = (float(x), float(y))  # placed there; never acted: final stays NaN
            return result

        def observed(phase: str, watch=None):
            """The on_step of a phase: ``watch`` (or nothing), then the observer."""
            if observer is None:
                return watch

            def on_step():
                if watch is not None:
                    watch()
                observer(phase, scene)
            return on_step

        ctl.hold(SETTLE_TIME, on_step=observed("settle"))
        if (bad := self._instability(scene)) is not None:
            result.status, result.reason = "unstable", f"before acting: {bad}"
            return result
        p0 = scene.object_position()
        result.init = (float(p0[0]), float(p0[1]))

        touched = [False]
        hand_geoms, obj_geoms = nominal["toucher_geoms"], nominal["object_geoms"]
        glitch: list[str] = []
        last = [p0]
        vadr = scene.object_dof_adr()

        def watch_glitch():
            """Record the first impossible motion of the object (checked once per control period)."""
            p = scene.object_position()
            speed = float(np.linalg.norm(d.qvel[vadr : vadr + 3]))
            jump = float(np.linalg.norm(p - last[0]))
            last[0] = p
            if glitch:
                return
            if speed > MAX_OBJECT_SPEED:
                glitch.append(f"the object moved at {speed:.1f} m/s at t = {d.time:.2f} s "
                              f"(no hand moves it faster than {MAX_OBJECT_SPEED:g} m/s)")
            elif jump > MAX_OBJECT_STEP:
                glitch.append(f"the object jumped {jump * 100:.0f} cm in {CONTROL_DT:g} s "
                              f"at t = {d.time:.2f} s")

        def watch_contacts():
            watch_glitch()
            for i in range(d.ncon):
                c = d.contact[i]
                if (c.geom1 in obj_geoms and c.geom2 in hand_geoms) or (
                    c.geom2 in obj_geoms and c.geom1 in hand_geoms
                ):
                    touched[0] = True
                    return

        for seg in plan.segments:
            on_step = observed(segment_phase(seg), watch_contacts)
            if seg.kind == "move":
                ctl.move_to(seg.target, seg.duration, on_step=on_step)
            elif seg.kind == "velocity":
                ctl.move_velocity(seg.velocity, seg.duration, on_step=on_step,
                                  x_stop=seg.x_stop)
            else:
                ctl.hold(seg.duration, on_step=on_step)
            if (bad := self._instability(scene) or (glitch[0] if glitch else None)) is not None:
                result.status, result.reason = "unstable", bad
                return result
        # lift off, go home, settle
        lift = ctl.effector_pose()[0] + np.array([0.0, 0.0, 0.06])
        ctl.move_to(lift, 0.4, on_step=observed("return", watch_contacts))
        ctl.move_to(ctl.home_position, 0.8, on_step=observed("return", watch_glitch))
        ctl.hold(SETTLE_TIME, on_step=observed("settle", watch_glitch))
        if (bad := self._instability(scene) or (glitch[0] if glitch else None)) is not None:
            result.status, result.reason = "unstable", bad
            return result
        p1 = scene.object_position()
        result.final = (float(p1[0]), float(p1[1]))
        result.touched = touched[0]
        result.sim_time = float(d.time)
        return result

    @staticmethod
    def _hand_collision(scene: Scene) -> list[int]:
        m = scene.model
        bodies = {m.geom_bodyid[g] for g in scene.hand_geoms}
        return [g for g in range(m.ngeom) if m.geom_bodyid[g] in bodies and m.geom_contype[g] != 0]

    def _check_reach(self, ctl: CartesianController, plan: ActionPlan) -> str:
        """'' when every waypoint of the plan is reachable, else the reason."""
        points = [seg.target for seg in plan.segments if seg.target is not None]
        for point in points:
            err = ctl.settle(point)
            if not err.reached:
                return (f"IK cannot reach {np.round(point, 3).tolist()}: error {err.position * 100:.1f} cm, "
                        f"{np.degrees(err.orientation):.0f} deg (tolerance 1 cm, 6 deg)")
        return ""

    @staticmethod
    def _instability(scene: Scene) -> str | None:
        d = scene.data
        if not np.all(np.isfinite(d.qpos)) or not np.all(np.isfinite(d.qvel)):
            return "NaN in the simulation state"
        warned = [mujoco.mjtWarning(i).name for i, w in enumerate(d.warning) if w.number > 0]
        if warned:
            return "MuJoCo warning " + ", ".join(warned)
        x, y, z = scene.object_position()
        if not (TABLE_X[0] < x < TABLE_X[1] and TABLE_Y[0] < y < TABLE_Y[1]) or z < TABLE_Z - 0.05:
            return f"the object left the table (at {x:.2f}, {y:.2f}, {z:.2f})"
        return None
