"""The view plan: which viewpoints each shape is seen from (published views, tool poses, object places).

- hands: the arm at the imagination pose (shoulder -50/60/0, elbow 40, wrist 0/0/0)
  perturbed as in the published views (docs/reference.md section 2: 15, 15 and 13 per
  posture), the head at the logged joints (neck pitch -30, roll 0, yaw +30, eyes 0);
- tools: held in the hand, a share of the views over the trials' tool region with the
  trials' tool orientation, the others held up pointing toward the eye
  (:data:`TOOL_TOWARD_EYE_POSES`: foreshortened, as the real tool views are);
- objects: on the table at seeded positions of the trials' hand region, seeded yaw; the
  pear lying on its side (:data:`OBJECTS_LYING`); the cups lie on their sides in their
  own models, in the trials too (``models/props.py``).

A plan is a pure function of (shape, view count, seed); the renders are
:mod:`icub_aff_sim.vision.silhouette`'s.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..config import MAX_VIEWS
from ..core.names import OBJECTS
from ..models import eye
from ..models.catalog import ToolCatalog
from ..models.postures import ARM_HOME_DEG, ARM_JOINTS, NECK_JOINTS
from ..sim.scene import ROBOT, TABLE_Z, Scene

#: The published views of the hand imagination (docs/reference.md section 2; the joints logged
#: in the dataset's hands_2017-03-27 file): per posture, (joint = value [deg]) changes
#: from the imagination pose, in the published order.
PUBLISHED_VIEWS: dict[str, tuple[dict[str, float], ...]] = {
    "straight": (
        {},
        {"l_wrist_prosup": 10}, {"l_wrist_prosup": 20}, {"l_wrist_prosup": -10}, {"l_wrist_prosup": -20},
        {"l_elbow": 30}, {"l_elbow": 50},
        {"l_elbow": 50, "l_wrist_prosup": 20}, {"l_elbow": 50, "l_wrist_prosup": -20},
        {"l_wrist_pitch": 10}, {"l_wrist_pitch": -10}, {"l_wrist_pitch": -20}, {"l_wrist_pitch": 20},
        {"l_wrist_pitch": 40},
        {},
    ),
    "arched": (
        {},
        {"l_wrist_prosup": 10}, {"l_wrist_prosup": -10}, {"l_wrist_prosup": 20}, {"l_wrist_prosup": -20},
        {"l_wrist_yaw": -10}, {"l_wrist_yaw": 10},
        {"l_wrist_yaw": 10, "l_wrist_pitch": 30}, {"l_wrist_yaw": 10, "l_wrist_pitch": 45},
        *({"l_shoulder_pitch": -60, "l_wrist_pitch": v} for v in (-10, -15, -20, -30)),
        *({"l_shoulder_pitch": -60, "l_wrist_pitch": -30, "l_wrist_prosup": v} for v in (-10, -20)),
    ),
    "bent": (
        {},
        {"l_wrist_prosup": 10}, {"l_wrist_prosup": -10},
        {"l_wrist_pitch": 15}, {"l_wrist_pitch": -15},
        {"l_wrist_yaw": -10},
        {"l_wrist_yaw": -15, "l_wrist_pitch": -10}, {"l_wrist_yaw": -15, "l_wrist_pitch": -30},
        {"l_wrist_yaw": -10, "l_wrist_pitch": -30},
        *({"l_shoulder_pitch": -60, "l_wrist_pitch": -30, "l_wrist_yaw": v} for v in (0, 8, -8)),
        {"l_shoulder_pitch": -60, "l_wrist_pitch": -40, "l_wrist_yaw": -8},
    ),
}
#: Views per tool and object in the published data (docs/reference.md section 4), at least 12;
#: the objects the 2017 data do not hold get 12 (the 2016 table has 10 of each object).
PUBLISHED_VIEW_COUNTS: dict[str, int] = {
    "stick": 13, "rake": 13, "hook": 13, "pear": 12, "lemon": 12, "wball": 12, "ylego": 13, "ycup": 12,
}
#: The value of ``views`` that asks for the published view list.
PUBLISHED = "published"

#: Single-joint perturbations of the imagination pose [deg], for ``--views N`` plans and
#: the tool views.
PERTURBED_VALUES_DEG: dict[str, tuple[float, ...]] = {
    "l_wrist_prosup": (-20, -10, 0, 10, 20),
    "l_wrist_pitch": (-40, -30, -20, -10, 0, 10, 20, 30, 40),
    "l_wrist_yaw": (-15, -10, -5, 0, 5, 10),
    "l_elbow": (30, 40, 50),
    "l_shoulder_pitch": (-60, -50),
}
#: Where objects stand for their views: the trials' hand region, root frame [m]
#: (x_min, x_max, y_min, y_max; ``config.NoiseConfig.hand_region``).
OBJECT_REGION = (-0.42, -0.32, -0.26, -0.14)
#: Where a held tool's working point is for its views: the trials' tool region, root
#: frame [m] (``config.NoiseConfig.tool_region``), and its height above the table [m]
#: (the actions' approach points are 3 to 9 cm above it).
TOOL_REGION = (-0.52, -0.42, -0.24, -0.14)
TOOL_HEIGHT = (0.03, 0.09)
#: Tool views held toward the eye (:data:`TOOL_TOWARD_EYE_POSES`): the shaft points within
#: this angle of the left eye [deg] (:func:`tool_line_of_sight`; 0 is straight at it), no
#: part of the tool nearer it than TOOL_EYE_CLEARANCE_M [m]. So seen, the 31 cm shaft is
#: foreshortened toward the real views' 1:5 and its near working end is the wide end of
#: a wedge, as in the real silhouettes (docs/calibration/tools.md).
TOOL_TOWARD_EYE_DEG = 25.0
TOOL_EYE_CLEARANCE_M = 0.10
#: Of a tool's views, the share held over the table as in the trials (rounded half to
#: even: 6 of 13); the others are held toward the eye. The share at which the hand-trained
#: network, on a run's trials, selects each tool as it does with the robot's own tool
#: views (`fidelity --against-views`): at campaign seeds 2017-2019 the same draw
#: selection, where 0.6 leaves the stick 0.15 below (docs/calibration/tools.md).
TOOL_OVER_TABLE_SHARE = 0.5
#: The arm poses [deg] (ARM_JOINTS order) of the tool views held toward the eye, with
#: each pose's shaft angle to the eye and nearest distance: package data, hashed into the
#: imagination's fingerprint. Kept by geometry alone (never by descriptors) by
#: ``python tools/tool_view_poses.py --left-or-below --clear-of-body --count 12`` at
#: seeds 2017 and 2018: the shaft within TOOL_TOWARD_EYE_DEG of the eye, every tool clear
#: of the robot's body (:func:`tool_in_robot` 0) and whole in the image, the working end
#: left of or below the fist as in every real tool view (docs/calibration/tools.md).
TOOL_TOWARD_EYE_POSES_FILE = "tool_toward_eye_poses.csv"


def _toward_eye_poses() -> tuple[tuple[float, ...], ...]:
    """The arm poses of :data:`TOOL_TOWARD_EYE_POSES_FILE`, in ARM_JOINTS order [deg]."""
    from ..models.assets import data_rows

    return tuple(tuple(float(r[j]) for j in ARM_JOINTS) for r in data_rows(TOOL_TOWARD_EYE_POSES_FILE))


#: The poses of the tool views held toward the eye (see TOOL_TOWARD_EYE_POSES_FILE).
TOOL_TOWARD_EYE_POSES: tuple[tuple[float, ...], ...] = _toward_eye_poses()
#: Objects shown lying on their side in their views, with the height of their axis over
#: the table [m] (their widest radius): the published pear silhouettes are those of a
#: pear lying down. The trials keep the pear standing (docs/calibration/views.md).
OBJECTS_LYING: dict[str, float] = {"pear": 0.031}


def tool_line_of_sight(scene: Scene, arm_deg) -> tuple[float, float]:
    """How a held tool points at the left eye with the arm at ``arm_deg`` [deg] and the
    head at the logged joints: the angle between the shaft (the tool body's origin in the
    fist to the ``effector`` working point) and the line from the fist to the eye [deg]
    (0: pointing straight at the eye, 90: across the view), and the distance of the
    working point and the tool geoms' centres from the eye [m] (the nearest)."""
    m, d = scene.model, scene.data
    for joints, values in ((ARM_JOINTS, arm_deg), (NECK_JOINTS, eye.LOGGED_NECK_DEG)):
        for joint, value in zip(joints, values, strict=True):
            d.qpos[scene.joint_qpos_adr(joint)] = np.radians(value)
    mujoco.mj_kinematics(m, d)  # positions only: cheap enough for a search of the joint space
    eye_xyz = eye.left_eye_pose(neck_deg=eye.LOGGED_NECK_DEG)[:3, 3]
    grip = d.xpos[m.body(f"{ROBOT}{scene.manipulator}/tool").id]
    tip = d.site(scene.effector_site).xpos
    shaft, to_eye = tip - grip, eye_xyz - grip
    cos = shaft @ to_eye / (np.linalg.norm(shaft) * np.linalg.norm(to_eye))
    near = np.linalg.norm(np.vstack([d.geom_xpos[scene.tool_geoms], tip]) - eye_xyz, axis=1).min()
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))), float(near)


def tool_in_robot(scene: Scene) -> float:
    """How deep the held tool reaches into the robot's own body at the current pose [m]:
    the deepest overlap of a tool geom with any robot visual geom outside the hand that
    holds it (the trunk, head, arm); 0 when the tool is clear. MuJoCo's geom distance
    works on the meshes' convex hulls, so this can only overstate an overlap (by too much
    to check the arm against the trunk: the hulls of neighbouring links overlap by 4-10 cm
    at the imagination pose). A real tool cannot pass through the robot's chest: a pose
    with an overlap is not a view the robot had."""
    m, d = scene.model, scene.data
    robot = {b for b in range(m.nbody) if m.body(b).name.startswith(ROBOT)
             and not m.body(b).name.removeprefix(ROBOT).startswith("l_hand")}
    body = [g for g in range(m.ngeom) if m.geom_group[g] == 2 and m.geom_bodyid[g] in robot]
    deepest = 0.0
    for t in scene.tool_geoms:
        for g in body:
            deepest = min(deepest, mujoco.mj_geomDistance(m, d, int(t), g, 0.01, None))
    return float(-deepest) if deepest < 0 else 0.0


@dataclass(frozen=True)
class View:
    """One viewpoint: the arm pose [deg]; for objects, where the object stands and its yaw."""

    index: int
    arm_deg: tuple[float, ...] = ARM_HOME_DEG
    object_xy: tuple[float, float] = (-0.37, -0.20)  # [m], root frame
    object_yaw: float = 0.0  # [rad]
    label: str = "home"
    #: for tools: where the arm holds the tool's working point, root frame [m] (the arm
    #: pose is then the IK solution of the trials' controller, with the tool orientation)
    effector_xyz: tuple[float, float, float] | None = None


def _pose(changes: dict[str, float]) -> tuple[float, ...]:
    pose = [float(v) for v in ARM_HOME_DEG]
    for joint, value in changes.items():
        pose[ARM_JOINTS.index(joint)] = float(value)
    return tuple(pose)


def _label(changes: dict[str, float]) -> str:
    return ", ".join(f"{j.removeprefix('l_')} {v:g}" for j, v in changes.items()) or "home"


def _single_joint_views() -> list[dict[str, float]]:
    """The distinct single-joint perturbations of the imagination pose, home first."""
    home = {j: float(v) for j, v in zip(ARM_JOINTS, ARM_HOME_DEG, strict=True)}
    out: list[dict[str, float]] = [{}]
    for joint, values in PERTURBED_VALUES_DEG.items():
        for v in values:
            if float(v) != home[joint]:
                out.append({joint: float(v)})
    return out


def published_view_count(shape: str, catalog: ToolCatalog | None = None) -> int:
    """How many views the published list has for ``shape`` (at least 12 for tools, objects)."""
    (catalog or ToolCatalog.builtin()).check_shape(shape)
    if shape in PUBLISHED_VIEWS:
        return len(PUBLISHED_VIEWS[shape])
    return PUBLISHED_VIEW_COUNTS.get(shape, 12)


def check_views(n_views: int | str) -> int | str:
    """``n_views`` if it is a count in 1..MAX_VIEWS or ``"published"``, else ConfigError."""
    if n_views == PUBLISHED:
        return n_views
    from ..config import count_within

    return count_within(n_views, "--views", MAX_VIEWS, "per shape: each is rendered and "
                        "described, ~0.15 s a view", kind=f"a count or {PUBLISHED!r}")


def view_plan(shape: str, n_views: int | str, seed: int,
              catalog: ToolCatalog | None = None) -> list[View]:
    """The viewpoints of ``shape``, a pure function of (shape, n_views, seed).

    ``n_views="published"``: hands get the published perturbations (15, 15, 13), tools
    and objects :func:`published_view_count` views. With a count, hands take the
    published list first, then the single-joint perturbations in a seeded order, then
    poses drawing every perturbed joint at once. Tools (:func:`_tool_plan`): a share
    :data:`TOOL_OVER_TABLE_SHARE` held with the trials' tool orientation, the working
    point at seeded places of :data:`TOOL_REGION` and heights :data:`TOOL_HEIGHT` over
    the table; the others at :data:`TOOL_TOWARD_EYE_POSES`. Objects: seeded positions in
    :data:`OBJECT_REGION` and seeded yaws. ``catalog``: the run's manipulators (default:
    the built-in ones).
    """
    (catalog or ToolCatalog.builtin()).check_shape(shape)
    check_views(n_views)
    n = published_view_count(shape, catalog) if n_views == PUBLISHED else int(n_views)
    rng = np.random.default_rng([seed, sum(map(ord, shape)), len(shape)])
    if shape in OBJECTS:
        x0, x1, y0, y1 = OBJECT_REGION
        return [
            View(index=i, object_xy=(float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))),
                 object_yaw=float(rng.uniform(0, 2 * np.pi)), label="table")
            for i in range(n)
        ]
    if shape not in PUBLISHED_VIEWS:  # a tool: held over the table, or up toward the eye
        return _tool_plan(n, rng)
    singles = _single_joint_views()
    ordered = list(PUBLISHED_VIEWS[shape]) + [singles[k] for k in rng.permutation(len(singles))]
    while len(ordered) < n:
        ordered.append({j: float(rng.uniform(min(v), max(v))) for j, v in PERTURBED_VALUES_DEG.items()})
    return [View(index=i, arm_deg=_pose(c), label=_label(c)) for i, c in enumerate(ordered[:n])]


def _tool_plan(n: int, rng: np.random.Generator) -> list[View]:
    """``n`` tool views: :data:`TOOL_OVER_TABLE_SHARE` of them (rounded) held over the
    table as in the trials, the others at :data:`TOOL_TOWARD_EYE_POSES` in a seeded order
    (cycled when there are more views than poses), the two kinds in a seeded order."""
    x0, x1, y0, y1 = TOOL_REGION
    n_over = min(n, round(n * TOOL_OVER_TABLE_SHARE))
    over = rng.permutation(np.arange(n) < n_over)
    poses = rng.permutation(len(TOOL_TOWARD_EYE_POSES))
    views, k = [], 0
    for i, held_over in enumerate(over):
        if held_over:
            xyz = (float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)), TABLE_Z + float(rng.uniform(*TOOL_HEIGHT)))
            views.append(View(index=i, effector_xyz=xyz, label="over the table"))
        else:
            pose = TOOL_TOWARD_EYE_POSES[poses[k % len(poses)]]
            views.append(View(index=i, arm_deg=tuple(float(v) for v in pose), label="toward the eye"))
            k += 1
    return views



__all__ = [
    "PUBLISHED", "PUBLISHED_VIEWS", "PUBLISHED_VIEW_COUNTS", "PERTURBED_VALUES_DEG", "OBJECT_REGION",
    "TOOL_REGION", "TOOL_HEIGHT", "TOOL_TOWARD_EYE_DEG", "TOOL_EYE_CLEARANCE_M", "TOOL_OVER_TABLE_SHARE",
    "TOOL_TOWARD_EYE_POSES_FILE", "TOOL_TOWARD_EYE_POSES", "OBJECTS_LYING", "View", "view_plan",
    "published_view_count", "check_views", "tool_line_of_sight", "tool_in_robot",
]
