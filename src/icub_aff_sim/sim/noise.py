"""A trial's randomness: every value drawn from its seed (TrialNoise, draw_noise and the
seed's sub-streams) and how the draws enter the plan and the scene.

The draws are a pure function of the trial's seed and the ``[noise]`` config (no
simulation): the object's placement and yaw, a shared offset of the plan's points, timing
jitter, friction and mass, and the robot's own noise (its vision's estimate of the
object, the controller's misses at the waypoints and its speed, the finger targets, how a
tool sits in the hand). docs/noise.md describes the sources; docs/calibration/noise.md
their magnitudes.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..config import NoiseConfig
from ..models.catalog import ToolCatalog
from ..models.postures import FINGER_JOINTS, FINGER_LIMITS_DEG, hand_posture
from .actions import ActionPlan, plan_action, with_waypoint_errors
from .frames import axis_rotation
from .scene import TABLE_Z, Scene
from .spec import TrialSpec

#: Height of the object point the plans are relative to, above the table [m]. The robot
#: located objects on the table plane; docs/reference.md section 1 derives the table height from
#: exactly that (safety floor z >= -0.13 m = table + the 4 cm approach offset).
OBJECT_REFERENCE_HEIGHT = 0.0
#: A trial's motion runs at most this factor faster (or slower) than the plan's nominal
#: timing, whatever its timing jitter and speed factor (``speed_sd``) multiply to: the
#: robot ran its actions with fixed trajectory times and its speed varied around them,
#: not by the log-normal's tail. Unbounded, a 2-sd draw of the tools' 0.6 rolls 3.3x
#: faster (the tool's tip over 3.7 m/s, far past what the iCub's arm does) and taps the
#: pear off the table: 3 of the paper's 480 trials, at factors 2.2, 2.8 and 4.6, and in
#: the wide soak (timing +-30%) 2 of 2,016 at 2 x 1.3 (measured). The draws keep their
#: streams; only the product is bounded, in trial_plan. 1.5 rather than 2: the tools' speed
#: spread (speed_sd) was fitted on the pear and the brick, which slide to a stop within a
#: centimetre of the tool whatever its speed, and the paper's cells are the same at 1.5 and
#: at 2 (43 and 45 of 48 means within 1.5 sd, tools' spread 0.71 and 0.70); a ball leaves
#: the tool at its speed and rolls a distance that grows with the square of it: of the
#: held-out lemon, ball and cup trials, those with factors past 1.6 ended off the table
#: 4 times as often as the others (docs/calibration/contacts.md).
SPEED_FACTOR_LIMIT = 1.5

#: Sub-streams of a trial's seed, one per source of the robot's own noise. The placement,
#: yaw, offset, timing, friction and mass come from the main stream, always in that order,
#: so with the robot's noise at zero a trial's numbers are those of these six alone; each
#: robot-noise source reads only its own stream, so turning one on changes no other draw.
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
    # the main stream's draws, always in the same order so a trial's numbers depend on its seed alone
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


def tool_pose(scene: Scene) -> dict:
    """The held tool's body, its geoms and its sites, with their nominal poses: the
    body's in the hand's mount, the sites' in the body."""
    m = scene.model
    bodies = {int(m.geom_bodyid[g]) for g in scene.tool_geoms}
    if len(bodies) != 1:
        raise ValueError(f"a held tool is one body; {scene.manipulator!r} has {len(bodies)}")
    body = bodies.pop()
    geoms = np.flatnonzero(m.geom_bodyid == body)
    sites = np.flatnonzero(m.site_bodyid == body)
    return {"body": body, "geoms": geoms, "sites": sites,
            "body_pos": m.body_pos[body].copy(), "body_quat": m.body_quat[body].copy(),
            "site_pos": m.site_pos[sites].copy(), "site_quat": m.site_quat[sites].copy()}


def grasp_rotation(grasp: Grasp) -> np.ndarray:
    """The grasp's rotation in the tool's frame (z along the shaft, tip at -z).

    While acting, the tool's frame is the effector orientation ``tool_rotation()``,
    whose -y axis is the world's vertical and x the horizontal normal to the shaft: yaw
    turns about y, tilt about x, roll about z.
    """
    return axis_rotation(1, grasp.yaw) @ axis_rotation(0, grasp.tilt) @ axis_rotation(2, grasp.roll)


def place_tool(m: mujoco.MjModel, pose: dict, grasp: Grasp) -> None:
    """Put the tool (``pose``: :func:`tool_pose`) in the hand as ``grasp`` holds it, about
    the grasp point (the tool frame's origin).

    The tool's body moves, so its geoms, its mass and the boxes MuJoCo's collision
    pruning keeps in the body's frame move with it. Moving the geoms inside a body that
    stays put would leave those boxes where the geoms were compiled, and the parts
    outside them (the stick's end, the rake's bar, the hook's tip: the working points,
    slid 3 cm out on average) would pass through objects untouched. The sites move back
    by the inverse: the effector stays where the robot believes its tool's working point
    is.
    """
    body, sites = pose["body"], pose["sites"]
    # MuJoCo gives a site compiled in its body's orientation the body's own and then
    # ignores site_quat, which here must turn it back against the grasp
    m.site_sameframe[sites] = mujoco.mjtSameFrame.mjSAMEFRAME_NONE
    m.body_pos[body] = pose["body_pos"]
    m.body_quat[body] = pose["body_quat"]
    m.site_pos[sites] = pose["site_pos"]
    m.site_quat[sites] = pose["site_quat"]
    if grasp.is_nominal:
        return
    r = grasp_rotation(grasp)
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, r.ravel())
    shift = np.array([0.0, 0.0, -grasp.slide])
    # the grasp about the tool frame's origin, after the body's nominal pose in the mount
    r0 = np.zeros(9)
    mujoco.mju_quat2Mat(r0, pose["body_quat"])
    m.body_pos[body] = pose["body_pos"] + r0.reshape(3, 3) @ shift
    mujoco.mju_mulQuat(m.body_quat[body], pose["body_quat"], q)
    q_inv = np.zeros(4)
    mujoco.mju_negQuat(q_inv, q)
    for k, s in enumerate(sites):
        m.site_pos[s] = r.T @ (pose["site_pos"][k] - shift)
        out = np.zeros(4)
        mujoco.mju_mulQuat(out, q_inv, pose["site_quat"][k])
        m.site_quat[s] = out


def finger_targets(scene: Scene, offsets_deg: tuple[tuple[str, float], ...]) -> dict[str, float]:
    """Finger targets [rad]: the posture's plus the drawn offsets, inside the joint limits."""
    base = hand_posture(scene.manipulator).finger_targets_deg()
    out = {}
    for joint, delta in offsets_deg:
        lo, hi = FINGER_LIMITS_DEG[joint]
        out[joint] = float(np.radians(min(max(base[joint] + delta, lo), hi)))
    return out
