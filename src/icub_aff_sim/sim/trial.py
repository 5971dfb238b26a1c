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
from dataclasses import asdict, dataclass, replace

import mink
import mujoco
import numpy as np

from ..config import NoiseConfig
from ..core.errors import IcubAffSimError, UnsafeActionError
from ..core.numerics import note_unpinned
from ..models.catalog import ToolCatalog
from ..models.postures import ARM_HOME_DEG, FINGER_JOINTS, FINGER_LIMITS_DEG, hand_posture
from ..storage.schema import TrialStatus
from .actions import ActionPlan, plan_action, with_waypoint_errors
from .control import (
    CONTROL_DT,
    HAND_ROTATION,
    REACH_POSTURE_COST,
    CartesianController,
    tool_rotation,
)
from .scene import TABLE_X, TABLE_Y, TABLE_Z, Scene, build_scene

#: Settling time after placing the object and after returning home [s].
SETTLE_TIME = 0.3
#: Height of the object point the plans are relative to, above the table [m]. The robot
#: located objects on the table plane; docs/reference.md section 1 derives the table height from
#: exactly that (safety floor z >= -0.13 m = table + the 4 cm approach offset).
OBJECT_REFERENCE_HEIGHT = 0.0
#: Fastest the object may move [m/s]: a hand moving at the iCub's speeds gives it well
#: under 1.5 m/s (the widest soak's fastest ok trial: 1.2 m/s); more is a physics glitch.
MAX_OBJECT_SPEED = 3.0
#: Farthest the object may move between two control periods [m] (a jump, at that speed).
MAX_OBJECT_STEP = MAX_OBJECT_SPEED * CONTROL_DT
#: A trial's motion runs at most this factor faster (or slower) than the plan's nominal
#: timing, whatever its timing jitter and speed factor (``speed_sd``) multiply to: the
#: robot ran its actions with fixed trajectory times and its speed varied around them,
#: not by the log-normal's tail. Unbounded, a 2-sd draw of the tools' 0.6 rolls 3.3x
#: faster (the tool's tip over 3.7 m/s, far past what the iCub's arm does) and taps the
#: pear off the table: 3 of the paper's 480 trials, at factors 2.2, 2.8 and 4.6, and in
#: the wide soak (timing +-30%) 2 of 2,016 at 2 x 1.3 (measured). The draws keep their
#: streams; only the product is bounded, in trial_plan.
SPEED_FACTOR_LIMIT = 2.0


#: How finely a tool's carry-through is shortened to the arm's reach [m]
#: (TrialRunner._reachable_extension: bisection of tool_roll_extra, 0.06 m in 5 halvings).
EXTENSION_RESOLUTION = 0.002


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


def _unreachable_reason(point, err) -> str:
    return (f"IK cannot reach {np.round(point, 3).tolist()}: error {err.position * 100:.1f} cm, "
            f"{np.degrees(err.orientation):.0f} deg (tolerance 1 cm, 6 deg)")


def _reach(ctl: CartesianController, point):
    """Settle the IK reference onto ``point`` [m] from where it stands: with the
    controller's own posture task, and where that misses once more from the same start
    with ``REACH_POSTURE_COST`` (a tenth of the posture task), the way the iCub's solver
    puts position before its rest posture. A point the first solve reaches keeps its
    configuration, so every plan the controller reached before is checked as before. Two
    misses: the error of the closer one (the pose the robot's controller converges to)."""
    start = ctl.configuration.q.copy()
    err = ctl.settle(point)
    if err.reached:
        return err
    ctl.configuration.update(start)
    second = ctl.settle(point, posture_cost=REACH_POSTURE_COST)
    return second if second.reached or second.position < err.position else err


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
    status: TrialStatus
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
            "status": str(self.status),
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


#: The phases a trial's observer is told of, in order (docs/reference.md section 3): settle
#: (object placed, arm at home; again at the end), approach (to the initial and final
#: approach points), pause, roll (the motion through the object), return (lift, home).
PHASES: tuple[str, ...] = ("settle", "approach", "pause", "roll", "return")
#: ``observer(phase, scene)``: see :meth:`TrialRunner.run`.
Observer = Callable[[str, Scene], None]


def segment_phase(seg) -> str:
    """The phase of one segment of an action plan."""
    return "roll" if seg.contact else "pause" if seg.kind == "pause" else "approach"


#: Sub-streams of a trial's seed, one per physical source added in issue 12. The draws
#: of the original sources (placement, yaw, offset, timing, friction, mass) stay on the
#: main stream in their original order, so with the new sources at zero a trial is
#: bit-for-bit what it was; each new source reads only its own stream, so turning one on
#: changes no other draw.
_STREAMS = {"vision": 1, "tracking": 2, "fingers": 3, "grasp": 4, "speed": 5}
#: Finger joints whose targets the finger noise perturbs (flexion; not adduction, not the
#: thumb's rotation, which the iCub does not servo in these postures).
NOISY_FINGER_JOINTS: tuple[str, ...] = tuple(j for j in FINGER_JOINTS if j not in (
    "l_hand_index_adduction_joint", "l_hand_thumb_rotation_joint"))


@dataclass(frozen=True)
class Grasp:
    """How the tool sits in the hand, relative to the nominal grasp the controller assumes."""

    slide: float = 0.0  # [m] along the handle; > 0 holds it further back (the tip reaches out)
    yaw: float = 0.0  # [rad] about the vertical at the grasp: the tip swings in the table plane
    tilt: float = 0.0  # [rad] about the horizontal normal to the shaft: the tip goes down (> 0)
    roll: float = 0.0  # [rad] about the shaft: turns the rake's bar and the hook's tip

    @property
    def is_nominal(self) -> bool:
        return self.slide == self.yaw == self.tilt == self.roll == 0.0


@dataclass(frozen=True)
class TrialNoise:
    """Every random value of one trial: a pure function of its seed and the noise config."""

    x: float  # [m] true object position on the table, root frame
    y: float
    yaw: float  # [rad] object yaw
    offset: tuple[float, float, float]  # [m] shared offset of the plan's points
    time_scale: float  # x the roll's trajectory time
    friction_scale: float  # x the object's nominal sliding friction
    mass_scale: float  # x the object's nominal mass and inertia
    vision_error: tuple[float, float] = (0.0, 0.0)  # [m] estimate - truth, x and y
    approach_error: tuple[float, float, float] = (0.0, 0.0, 0.0)  # [m] controller, approach point
    roll_error: tuple[float, float, float] = (0.0, 0.0, 0.0)  # [m] controller, end of the roll
    finger_offsets_deg: tuple[tuple[str, float], ...] = ()  # per finger joint [deg]
    grasp: Grasp = Grasp()
    speed_scale: float = 1.0  # x the roll's speed (the controller's trial-to-trial speed)
    roll_extra: float = 0.0  # [m] a tool's tap or push roll goes this much further

    @property
    def estimated_centre(self) -> tuple[float, float, float]:
        """Where the robot believes the object is [m]: the plan's reference point."""
        return (self.x + self.vision_error[0], self.y + self.vision_error[1],
                TABLE_Z + OBJECT_REFERENCE_HEIGHT)


def draw_noise(spec: TrialSpec, noise: NoiseConfig,
               catalog: ToolCatalog | None = None) -> TrialNoise:
    """Draw every random value of the trial ``spec`` from its seed (no simulation);
    ``catalog``: the run's manipulators (default: the built-in ones)."""
    rng = np.random.default_rng(spec.seed)
    is_tool = (catalog or ToolCatalog.builtin()).is_tool(spec.manipulator)
    # the original draws, always in the same order so a trial's numbers depend on its seed alone
    region = noise.tool_region if is_tool else noise.hand_region
    x = rng.uniform(region[0], region[1])
    y = rng.uniform(region[2], region[3])
    yaw = rng.uniform(0, 2 * np.pi) if noise.yaw else 0.0
    offset = np.zeros(3)
    if noise.offset_sd > 0:  # horizontal only: the plans already touch the safety floor
        offset[:2] = rng.normal(0.0, noise.offset_sd, 2)
    time_scale = rng.uniform(1 - noise.timing_jitter, 1 + noise.timing_jitter)
    f_scale = rng.uniform(*noise.friction_range)
    m_scale = rng.uniform(*noise.mass_range)

    def stream(name: str) -> np.random.Generator:
        return np.random.default_rng([spec.seed, _STREAMS[name]])

    kind = 1 if is_tool else 0
    vision = stream("vision").normal(0.0, 1.0, 2) * (noise.vision_sd[kind], noise.vision_lateral_sd[kind])
    track = stream("tracking").normal(0.0, 1.0, 4) * noise.tracking_sd[kind]
    fingers: tuple[tuple[str, float], ...] = ()
    if not is_tool and noise.finger_sd > 0:
        f = stream("fingers").normal(0.0, noise.finger_sd, len(NOISY_FINGER_JOINTS))
        fingers = tuple((j, float(v)) for j, v in zip(NOISY_FINGER_JOINTS, f, strict=True))
    speed = 1.0
    if noise.speed_sd[kind] > 0:
        speed = float(np.exp(stream("speed").normal(0.0, noise.speed_sd[kind])))
    grasp = Grasp()
    if is_tool:
        g = stream("grasp").normal(0.0, 1.0, 4)
        grasp = Grasp(
            slide=float(noise.grasp_slide_mean + g[0] * noise.grasp_slide_sd),
            yaw=float(np.radians(g[1] * noise.grasp_yaw_sd)),
            tilt=float(np.radians(g[2] * noise.grasp_tilt_sd)),
            roll=float(np.radians(g[3] * noise.grasp_roll_sd)),
        )
    return TrialNoise(
        x=float(x), y=float(y), yaw=float(yaw), offset=tuple(float(v) for v in offset),
        time_scale=float(time_scale), friction_scale=float(f_scale), mass_scale=float(m_scale),
        vision_error=(float(vision[0]), float(vision[1])),
        approach_error=(float(track[0]), float(track[1]), 0.0),
        roll_error=(float(track[2]), float(track[3]), 0.0),
        finger_offsets_deg=fingers, grasp=grasp, speed_scale=speed,
        roll_extra=float(noise.tool_roll_extra) if is_tool else 0.0,
    )


def trial_plan(spec: TrialSpec, drawn: TrialNoise,
               catalog: ToolCatalog | None = None) -> ActionPlan:
    """The plan the robot executes: made from its estimate of the object, with the
    controller's errors at the waypoints. Raises UnsafeActionError like plan_action."""
    time_scale = float(np.clip(drawn.time_scale / drawn.speed_scale,
                               1.0 / SPEED_FACTOR_LIMIT, SPEED_FACTOR_LIMIT))
    plan = plan_action(spec.action, spec.manipulator, np.array(drawn.estimated_centre),
                       offset=np.array(drawn.offset), time_scale=time_scale,
                       roll_extra=drawn.roll_extra, catalog=catalog)
    return with_waypoint_errors(plan, drawn.approach_error, drawn.roll_error)


def _tool_geom_pose(scene: Scene) -> dict:
    """Every geom of the tool's bodies with its nominal pose in its body's frame."""
    m = scene.model
    tool_bodies = {int(m.geom_bodyid[g]) for g in scene.tool_geoms}
    geoms = np.array([g for g in range(m.ngeom) if int(m.geom_bodyid[g]) in tool_bodies], dtype=int)
    return {"geoms": geoms, "pos": m.geom_pos[geoms].copy(), "quat": m.geom_quat[geoms].copy()}


def grasp_rotation(grasp: Grasp) -> np.ndarray:
    """The grasp's rotation in the tool's frame (z along the shaft, tip at -z).

    While acting, the tool's frame is the effector orientation ``tool_rotation()``,
    whose -y axis is the world's vertical and x the horizontal normal to the shaft: yaw
    turns about y, tilt about x, roll about z.
    """
    def rot(axis: int, angle: float) -> np.ndarray:
        c, s_ = np.cos(angle), np.sin(angle)
        i, j = [k for k in range(3) if k != axis]
        r = np.eye(3)
        r[i, i], r[i, j], r[j, i], r[j, j] = c, -s_, s_, c
        return r

    return rot(1, grasp.yaw) @ rot(0, grasp.tilt) @ rot(2, grasp.roll)


def _place_tool(m: mujoco.MjModel, pose: dict, grasp: Grasp) -> None:
    """Move the tool's geoms to ``grasp`` about the grasp point (the tool frame's origin).

    Only the geoms move: the effector site stays, as the robot's belief of where its tool's
    working point is.
    """
    geoms = pose["geoms"]
    if grasp.is_nominal:
        m.geom_pos[geoms] = pose["pos"]
        m.geom_quat[geoms] = pose["quat"]
        return
    r = grasp_rotation(grasp)
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, r.ravel())
    shift = np.array([0.0, 0.0, -grasp.slide])
    for k, g in enumerate(geoms):
        m.geom_pos[g] = r @ pose["pos"][k] + shift
        out = np.zeros(4)
        mujoco.mju_mulQuat(out, q, pose["quat"][k])
        m.geom_quat[g] = out


def _fingers(scene: Scene, offsets_deg: tuple[tuple[str, float], ...]) -> dict[str, float]:
    """Finger targets [rad]: the posture's plus the drawn offsets, inside the joint limits."""
    base = hand_posture(scene.manipulator).finger_targets_deg()
    out = {}
    for joint, delta in offsets_deg:
        lo, hi = FINGER_LIMITS_DEG[joint]
        out[joint] = float(np.radians(min(max(base[joint] + delta, lo), hi)))
    return out


class TrialRunner:
    """Runs trials, reusing one compiled scene per (manipulator, object) in this process."""

    def __init__(self, noise: NoiseConfig | None = None, catalog: ToolCatalog | None = None):
        note_unpinned()  # a process not started with the pinned numerics: say so, once
        self.noise = noise or NoiseConfig()
        #: the run's manipulators: the built-in ones and its generated tools
        self.catalog = catalog or ToolCatalog.builtin()
        self._scenes: dict[tuple[str, str], tuple[Scene, CartesianController, dict]] = {}
        # per scene: its controller and the object's nominal parameters and geoms

    def _scene(self, man: str, obj: str):
        key = (man, obj)
        if key not in self._scenes:
            is_tool = self.catalog.is_tool(man)
            scene = build_scene(man, obj, catalog=self.catalog,
                                grasp_compliance=self.noise.grasp_compliance if is_tool else 0.0)
            rot = tool_rotation() if is_tool else HAND_ROTATION
            ctl = CartesianController(scene, rotation=rot)
            m = scene.model
            body = int(m.geom_bodyid[scene.object_geoms[0]])  # the object's own body
            nominal = {
                "friction": m.geom_friction[scene.object_geoms].copy(),
                "mass": float(m.body_mass[body]),
                "inertia": m.body_inertia[body].copy(),
                "body": body,
                # geoms whose contact with the object counts as a touch
                "toucher_geoms": set(scene.tool_geoms.tolist() if is_tool
                                     else self._hand_collision(scene)),
                "object_geoms": set(scene.object_geoms.tolist()),
                # every geom of the held tool, with its nominal pose in the tool's frame
                "tool_geom_pose": _tool_geom_pose(scene) if is_tool else None,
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

    def execute(self, spec: TrialSpec, drawn: TrialNoise,
                observer: Observer | None = None) -> TrialResult:
        """Run ``spec`` with the noise already drawn for it (:func:`draw_noise`);
        ``observer``: see :meth:`run`."""
        scene, ctl, nominal = self._scene(spec.manipulator, spec.object)
        m, d = scene.model, scene.data
        x, y, yaw = drawn.x, drawn.y, drawn.yaw
        f_scale, m_scale = drawn.friction_scale, drawn.mass_scale

        mujoco.mj_resetData(m, d)
        m.geom_friction[scene.object_geoms] = nominal["friction"] * np.array([f_scale, 1.0, 1.0])
        m.body_mass[nominal["body"]] = nominal["mass"] * m_scale
        m.body_inertia[nominal["body"]] = nominal["inertia"] * m_scale
        if nominal["tool_geom_pose"] is not None:
            _place_tool(m, nominal["tool_geom_pose"], drawn.grasp)
        scene.set_posture(arm_deg=ARM_HOME_DEG)
        if drawn.finger_offsets_deg:
            scene.set_joint_targets(_fingers(scene, drawn.finger_offsets_deg))
            mujoco.mj_forward(m, d)
        scene.place_object(x, y, yaw)
        result = TrialResult(spec, TrialStatus.OK, object_yaw=float(yaw), friction=float(m.geom_friction[scene.object_geoms[0], 0]),
                             mass=float(m.body_mass[nominal["body"]]))

        try:
            plan = trial_plan(spec, drawn, self.catalog)
        except UnsafeActionError as exc:
            result.status, result.reason = TrialStatus.UNSAFE, str(exc)
            result.init = (float(x), float(y))  # placed there; never acted: final stays NaN
            return result

        ctl.reset()
        unreachable = self._check_reach(ctl, plan)
        ctl.reset()
        shortened = ""
        if unreachable and drawn.roll_extra > 0:
            plan, unreachable, shortened = self._reachable_extension(ctl, spec, drawn, plan, unreachable)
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
        if (bad := self._instability(scene)) is not None:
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
            if (bad := self._instability(scene) or (glitch[0] if glitch else None)) is not None:
                result.status, result.reason = TrialStatus.UNSTABLE, bad
                return result
        # lift off, go home, settle
        lift = ctl.effector_pose()[0] + np.array([0.0, 0.0, 0.06])
        ctl.move_to(lift, 0.4, on_step=observed("return", watch_contacts))
        ctl.move_to(ctl.home_position, 0.8, on_step=observed("return", watch_glitch))
        ctl.hold(SETTLE_TIME, on_step=observed("settle", watch_glitch))
        if (bad := self._instability(scene) or (glitch[0] if glitch else None)) is not None:
            result.status, result.reason = TrialStatus.UNSTABLE, bad
            return result
        p1 = scene.object_position()
        result.final = (float(p1[0]), float(p1[1]))
        result.touched = touched[0]
        result.sim_time = float(d.time)
        result.reason = shortened
        return result

    @staticmethod
    def _hand_collision(scene: Scene) -> list[int]:
        m = scene.model
        bodies = {m.geom_bodyid[g] for g in scene.hand_geoms}
        return [g for g in range(m.ngeom) if m.geom_bodyid[g] in bodies and m.geom_contype[g] != 0]

    @staticmethod
    def _waypoints(plan: ActionPlan) -> list:
        return [seg.target for seg in plan.segments if seg.target is not None]

    @staticmethod
    def _first_unreachable(ctl: CartesianController, points) -> str:
        """'' when the IK settles onto each of ``points`` in turn, else the reason."""
        for point in points:
            err = _reach(ctl, point)
            if not err.reached:
                return _unreachable_reason(point, err)
        return ""

    def _check_reach(self, ctl: CartesianController, plan: ActionPlan) -> str:
        """'' when every waypoint of the plan is reachable, else the reason."""
        return self._first_unreachable(ctl, self._waypoints(plan))

    def _reachable_extension(self, ctl: CartesianController, spec: TrialSpec, drawn: TrialNoise,
                             plan: ActionPlan, unreachable: str) -> tuple[ActionPlan, str, str]:
        """A tool's tap or push whose carry-through (``drawn.roll_extra``) takes the end of
        the roll out of the arm's reach: the carry-through stops at the furthest point
        along the roll the IK still reaches (bisection to EXTENSION_RESOLUTION, each end
        settled from the approach configuration, as :meth:`_check_reach` settles it), the
        way the arm's momentum ends where the arm does. Returns (plan, unreachable reason,
        note): the nominal plan (no carry-through) unreachable gives that plan's reason
        and the trial is not attempted; else the shortened plan, "" and a note for the
        row's reason. A plan the carry-through does not change (a draw) keeps ``plan``
        and ``unreachable``."""
        nominal = trial_plan(spec, replace(drawn, roll_extra=0.0), self.catalog)
        if nominal == plan:
            return plan, unreachable, ""
        # the roll's end is the last waypoint, the carry-through moves nothing else
        if reason := self._first_unreachable(ctl, self._waypoints(nominal)[:-1]):
            return nominal, reason, ""
        q = ctl.configuration.q.copy()

        def roll_end(extra: float) -> tuple[ActionPlan, tuple, object]:
            ctl.configuration.update(q)
            p = nominal if extra == 0.0 else trial_plan(spec, replace(drawn, roll_extra=extra), self.catalog)
            end = p.segments[-1].target
            return p, end, _reach(ctl, end)

        best, end, err = roll_end(0.0)
        if not err.reached:
            return nominal, _unreachable_reason(end, err), ""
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

    @staticmethod
    def _instability(scene: Scene) -> str | None:
        d = scene.data
        if not np.all(np.isfinite(d.qpos)) or not np.all(np.isfinite(d.qvel)):
            return "NaN in the simulation state"
        warned = [mujoco.mjtWarning(i).name for i, w in enumerate(d.warning) if w.number > 0]
        if warned:
            return "MuJoCo warning " + ", ".join(warned)
        # off the table: its centre of mass is no longer over the table top (a pear lying
        # at the edge with its base over it is still on the table), or it fell
        x, y, z = scene.object_centre_of_mass()
        if not (TABLE_X[0] < x < TABLE_X[1] and TABLE_Y[0] < y < TABLE_Y[1]) or z < TABLE_Z - 0.05:
            return f"the object left the table (its centre at {x:.2f}, {y:.2f}, {z:.2f})"
        return None
