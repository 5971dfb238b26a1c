"""One trial: reset to home, place the object, settle, act, return, wait for rest, measure.

A trial's randomness comes only from its own seed (sim/noise.py): object placement and
yaw, small offsets of the motion, timing jitter, friction and mass, and the robot's own
noise. Whatever goes wrong is a status with a reason, never an exception:
``ok``, ``unsafe`` (the plan breaks the safety limits, not attempted), ``unreachable``
(the IK cannot bring the effector within tolerance of a waypoint, not attempted;
sim/reach.py), ``unstable`` (NaN, a MuJoCo warning, the object left the table, or it moved
in a way no hand could move it: faster than MAX_OBJECT_SPEED, or a jump between two control
periods), ``error`` (anything else, with its message). MuJoCo's own warnings go into
the trial's reason, not onto the terminal. A trial that did not run to its end records
NaN final position and effect (never a "no effect" of 0).
"""

from __future__ import annotations

from collections.abc import Callable

import mink
import mujoco
import numpy as np

from ..config import NoiseConfig, PhysicsConfig
from ..core.errors import IcubAffSimError, UnsafeActionError
from ..core.numerics import note_unpinned
from ..models.catalog import ToolCatalog
from ..models.postures import ARM_HOME_DEG
from ..storage.schema import TrialStatus
from .control import CONTROL_DT, CartesianController
from .frames import HAND_ROTATION, tool_rotation
from .noise import TrialNoise, draw_noise, finger_targets, place_tool, tool_pose, trial_plan
from .reach import check_reach, reachable_extension
from .scene import TABLE_X, TABLE_Y, TABLE_Z, Scene, build_scene
from .spec import TrialResult, TrialSpec

#: Settling time after placing the object, before the robot acts [s]. Shorter settles
#: (0.12 s) leave the object where it stands but shift every later step, and with them
#: the cells' means (docs/physics-cost.md).
SETTLE_TIME = 0.3
#: Longest wait after the return home for the object to come to rest [s]. Once it is at
#: rest (below REST_SPEED and REST_SPIN) the trial ends: a resting object moves less than
#: a millimetre in that time. The return home itself stays: on its way the hand or the
#: tool meets some objects again (a rake dragged a brick back 16 cm), which the effects
#: include (docs/physics-cost.md).
FINAL_SETTLE_TIME = 0.3
#: The object is at rest below this speed [m/s] and this angular speed [rad/s].
REST_SPEED = 0.003
REST_SPIN = 0.3
#: Fastest the object may move [m/s]: a hand moving at the iCub's speeds gives it well
#: under 1.5 m/s (the widest soak's fastest ok trial: 1.2 m/s); more is a physics glitch.
MAX_OBJECT_SPEED = 3.0
#: Farthest the object may move between two control periods [m] (a jump, at that speed).
MAX_OBJECT_STEP = MAX_OBJECT_SPEED * CONTROL_DT


#: The package's modules whose code decides a trial's physics (campaign scheduling and
#: the readers are not among them: they change no trial).
SIMULATOR_MODULES = ("sim", "models", "core/names", "core/numerics")


def simulator_fingerprint() -> str:
    """What simulates the trials beyond a config (:func:`assets.fingerprint` of
    :data:`SIMULATOR_MODULES`, the MJCF files, MuJoCo, mink, icub-models, NumPy, DAQP and
    the process's numerics, numerics.NumericsStatus.identity): recorded in
    a run's manifest, so trials of two simulators are never mixed in one run."""
    from ..models.assets import fingerprint

    return fingerprint(SIMULATOR_MODULES, ("mujoco", "mink", "icub-models", "numpy", "daqp"),
                       numerics=True)


#: The phases a trial's observer is told of, in order (docs/reference.md section 3): settle
#: (object placed, arm at home; again at the end), approach (to the initial and final
#: approach points), pause, roll (the motion through the object), return (lift, home; then
#: "settle" again until the object is at rest).
PHASES: tuple[str, ...] = ("settle", "approach", "pause", "roll", "return")
#: ``observer(phase, scene)``: see :meth:`TrialRunner.run`.
Observer = Callable[[str, Scene], None]


def segment_phase(seg) -> str:
    """The phase of one segment of an action plan."""
    return "roll" if seg.contact else "pause" if seg.kind == "pause" else "approach"


class TrialRunner:
    """Runs trials, reusing one compiled scene per (manipulator, object) in this process."""

    def __init__(self, noise: NoiseConfig | None = None, catalog: ToolCatalog | None = None,
                 physics: PhysicsConfig | None = None):
        note_unpinned()  # a process not started with the pinned numerics: say so, once
        self.noise = noise or NoiseConfig()
        #: how the scenes are integrated (the run's config's [physics])
        self.physics = physics or PhysicsConfig()
        #: the run's manipulators: the built-in ones and its generated tools
        self.catalog = catalog or ToolCatalog.builtin()
        self._scenes: dict[tuple[str, str], tuple[Scene, CartesianController, dict]] = {}
        # per scene: its controller and the object's nominal parameters and geoms

    def scene(self, man: str, obj: str) -> tuple[Scene, CartesianController, dict]:
        """The compiled scene of (``man``, ``obj``), built on first use, with its
        controller and the object's nominal parameters and geoms."""
        key = (man, obj)
        if key not in self._scenes:
            is_tool = self.catalog.is_tool(man)
            scene = build_scene(man, obj, catalog=self.catalog,
                                grasp_compliance=self.noise.grasp_compliance if is_tool else 0.0,
                                timestep=self.physics.timestep, sleep=self.physics.sleep)
            rot = tool_rotation() if is_tool else HAND_ROTATION
            # without sleep the object is never asleep: one step throughout
            ctl = CartesianController(scene, rotation=rot, rest_timestep=(
                self.physics.rest_timestep if self.physics.sleep else None))
            m = scene.model
            body = int(m.geom_bodyid[scene.object_geoms[0]])  # the object's own body
            nominal = {
                "friction": m.geom_friction[scene.object_geoms].copy(),
                "mass": float(m.body_mass[body]),
                "inertia": m.body_inertia[body].copy(),
                "body": body,
                # geoms whose contact with the object counts as a touch
                "toucher_geoms": set(scene.toucher_geoms()),
                "object_geoms": set(scene.object_geoms.tolist()),
                # the held tool's body, geoms and sites, with their nominal poses
                "tool_pose": tool_pose(scene) if is_tool else None,
            }
            self._scenes[key] = (scene, ctl, nominal)
        return self._scenes[key]

    def run(self, spec: TrialSpec, observer: Observer | None = None,
            drawn: TrialNoise | None = None) -> TrialResult:
        """Run one trial; ``observer(phase, scene)``, when given, is called after every
        control period (25 Hz of simulated time) with the phase's name (PHASES). It must
        only read the scene: the trial's numbers are the same with or without it.
        ``drawn``: the trial's noise, when not its own draw (draw_noise), e.g. nudged."""
        # MuJoCo's warnings (dm_control logs them through absl, onto the terminal) are
        # this trial's: they go into its reason
        warnings: list[str] = []
        previous = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(warnings.append)
        try:
            result = (self._run(spec, observer) if drawn is None
                      else self.execute(spec, drawn, observer))
        except IcubAffSimError as exc:
            result = TrialResult(spec, TrialStatus.ERROR, str(exc))
        except mink.MinkError as exc:
            result = TrialResult(spec, TrialStatus.UNREACHABLE, f"IK failed: {exc}")
        except (mujoco.FatalError, ValueError, FloatingPointError) as exc:
            result = TrialResult(spec, TrialStatus.ERROR, f"{type(exc).__name__}: {exc}")
        finally:
            mujoco.set_mju_user_warning(previous)
        if warnings:
            said = "MuJoCo: " + " | ".join(dict.fromkeys(w.strip() for w in warnings))
            if result.status == TrialStatus.OK:
                result.status, result.reason = TrialStatus.UNSTABLE, said
                result.final = (float("nan"), float("nan"))
            else:
                result.reason = f"{result.reason}; {said}" if result.reason else said
        return result

    def _run(self, spec: TrialSpec, observer: Observer | None = None) -> TrialResult:
        return self.execute(spec, draw_noise(spec, self.noise, self.catalog), observer)

    def set_up(self, spec: TrialSpec, drawn: TrialNoise) -> tuple[Scene, CartesianController, dict]:
        """The scene of ``spec`` as its trial starts: the drawn friction, mass and grasp,
        the data reset, the arm at home, the fingers, the object placed (not yet settled); with
        its controller and the object's nominal parameters (:meth:`scene`)."""
        scene, ctl, nominal = self.scene(spec.manipulator, spec.object)
        m, d = scene.model, scene.data
        m.geom_friction[scene.object_geoms] = (nominal["friction"]
                                               * np.array([drawn.friction_scale, 1.0, 1.0]))
        m.body_mass[nominal["body"]] = nominal["mass"] * drawn.mass_scale
        m.body_inertia[nominal["body"]] = nominal["inertia"] * drawn.mass_scale
        if nominal["tool_pose"] is not None:
            place_tool(m, nominal["tool_pose"], drawn.grasp)
        # the constants MuJoCo derives from masses and poses at compile time (the bodies'
        # inverse weights, which scale each contact's regularisation, the mean inertia,
        # which scales the solver's tolerance) made again for this trial's object mass and
        # grasp; at the nominal ones they are the compiler's, bit for bit. 0.15 ms. It
        # computes in ``d``, which the reset then clears for the trial.
        mujoco.mj_setConst(m, d)
        mujoco.mj_resetData(m, d)
        scene.set_posture(arm_deg=ARM_HOME_DEG)
        if drawn.finger_offsets_deg:
            scene.set_joint_targets(finger_targets(scene, drawn.finger_offsets_deg))
            mujoco.mj_forward(m, d)
        scene.place_object(drawn.x, drawn.y, drawn.yaw)
        return scene, ctl, nominal

    def execute(self, spec: TrialSpec, drawn: TrialNoise,
                observer: Observer | None = None) -> TrialResult:
        """Run ``spec`` with the noise already drawn for it (:func:`draw_noise`);
        ``observer``: see :meth:`run`."""
        scene, ctl, nominal = self.set_up(spec, drawn)
        m, d = scene.model, scene.data
        x, y, yaw = drawn.x, drawn.y, drawn.yaw
        result = TrialResult(spec, TrialStatus.OK, object_yaw=float(yaw), friction=float(m.geom_friction[scene.object_geoms[0], 0]),
                             mass=float(m.body_mass[nominal["body"]]))

        try:
            plan = trial_plan(spec, drawn, self.catalog)
        except UnsafeActionError as exc:
            result.status, result.reason = TrialStatus.UNSAFE, str(exc)
            result.init = (float(x), float(y))  # placed there; never acted: final stays NaN
            return result

        ctl.reset()
        unreachable = check_reach(ctl, plan)
        ctl.reset()
        shortened = ""
        if unreachable and drawn.roll_extra > 0:
            plan, unreachable, shortened = reachable_extension(
                ctl, spec, drawn, plan, unreachable, self.catalog)
            ctl.reset()
        if unreachable:
            result.status, result.reason = TrialStatus.UNREACHABLE, unreachable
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
        if (bad := self.instability(scene)) is not None:
            result.status, result.reason = TrialStatus.UNSTABLE, f"before acting: {bad}"
            return result
        p0 = scene.object_position()
        result.init = (float(p0[0]), float(p0[1]))

        touched = [False]
        hand_geoms, obj_geoms = nominal["toucher_geoms"], nominal["object_geoms"]
        glitch: list[str] = []
        last = [p0]
        vadr = scene.object_dof_adr()
        padr = scene.object_qpos_adr()  # object_position() without the lookup by name
        qpos = d.qpos
        # geom -> is the object's / is a toucher's, for the contact scan
        is_obj = np.zeros(m.ngeom, dtype=bool)
        is_obj[list(obj_geoms)] = True
        is_toucher = np.zeros(m.ngeom, dtype=bool)
        is_toucher[list(hand_geoms)] = True

        def watch_glitch():
            """Record the first impossible motion of the object (checked once per control period)."""
            p = qpos[padr : padr + 3].copy()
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
            if touched[0] or not d.ncon:
                return
            g = d.contact.geom  # (ncon, 2)
            a, b = g[:, 0], g[:, 1]
            if np.any((is_obj[a] & is_toucher[b]) | (is_obj[b] & is_toucher[a])):
                touched[0] = True

        for seg in plan.segments:
            on_step = observed(segment_phase(seg), watch_contacts)
            if seg.kind == "move":
                ctl.move_to(seg.target, seg.duration, on_step=on_step)
            elif seg.kind == "velocity":
                ctl.move_velocity(seg.velocity, seg.duration, on_step=on_step,
                                  x_stop=seg.x_stop)
            else:
                ctl.hold(seg.duration, on_step=on_step)
            if (bad := self.instability(scene) or (glitch[0] if glitch else None)) is not None:
                result.status, result.reason = TrialStatus.UNSTABLE, bad
                return result
        # lift off, go home, wait until the object is at rest
        lift = ctl.effector_pose()[0] + np.array([0.0, 0.0, 0.06])
        ctl.move_to(lift, 0.4, on_step=observed("return", watch_contacts))
        ctl.move_to(ctl.home_position, 0.8, on_step=observed("return", watch_glitch))
        self.wait_for_rest(ctl, scene, observed("settle", watch_glitch))
        if (bad := self.instability(scene) or (glitch[0] if glitch else None)) is not None:
            result.status, result.reason = TrialStatus.UNSTABLE, bad
            return result
        p1 = scene.object_position()
        result.final = (float(p1[0]), float(p1[1]))
        result.touched = touched[0]
        result.sim_time = float(d.time)
        result.reason = shortened
        return result

    @staticmethod
    def wait_for_rest(ctl: CartesianController, scene: Scene, on_step) -> None:
        """Hold the arm, a control period at a time, until the object is at rest or
        FINAL_SETTLE_TIME has passed."""
        d, vadr = scene.data, scene.object_dof_adr()
        for _ in range(round(FINAL_SETTLE_TIME / CONTROL_DT)):
            v = d.qvel[vadr : vadr + 6]
            if np.linalg.norm(v[:3]) < REST_SPEED and np.linalg.norm(v[3:]) < REST_SPIN:
                return
            ctl.hold(CONTROL_DT, on_step=on_step)

    @staticmethod
    def instability(scene: Scene) -> str | None:
        """Why the scene is no longer a trial's (NaN, a MuJoCo warning, the object off the
        table), or None."""
        d = scene.data
        if not np.all(np.isfinite(d.qpos)) or not np.all(np.isfinite(d.qvel)):
            return "NaN in the simulation state"
        counts = d.warning.number  # one array (iterating the warnings costs 0.1 ms)
        if counts.any():
            warned = [mujoco.mjtWarning(i).name for i in np.flatnonzero(counts)]
            return "MuJoCo warning " + ", ".join(warned)
        # off the table: its centre of mass is no longer over the table top (a pear lying
        # at the edge with its base over it is still on the table), or it fell
        x, y, z = scene.object_centre_of_mass()
        if not (TABLE_X[0] < x < TABLE_X[1] and TABLE_Y[0] < y < TABLE_Y[1]) or z < TABLE_Z - 0.05:
            return f"the object left the table (its centre at {x:.2f}, {y:.2f}, {z:.2f})"
        return None
