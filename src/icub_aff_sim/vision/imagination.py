"""The imagination: offscreen EGL renders of a manipulator or object from the robot's left eye.

Every view is what the iCub's left eye camera (``scene.EYE_CAMERA``: iKin's eye chain
on the head, the left camera's intrinsics at 320x240, :mod:`icub_aff_sim.eye`) sees:

- hands: the arm at the imagination pose (shoulder -50/60/0, elbow 40, wrist 0/0/0)
  perturbed as in the published views (docs/reference.md section 2: 15, 15 and 13 per posture),
  the head at the logged joints (neck pitch -30, roll 0, yaw +30, eyes 0);
- tools: held in the hand, a share of the views over the trials' tool region with the
  trials' tool orientation, the others held up pointing toward the eye
  (:data:`TOOL_TOWARD_EYE_POSES`: foreshortened, as the real tool views are), the head
  turned to look at the tool;
- objects: on the table at seeded positions of the trials' hand region, seeded yaw, the
  head turned to look at the object (a gaze, as the robot fixated what it segmented);
  the pear lying on its side (:data:`OBJECTS_LYING`).

Each view is a binary segmentation mask of the manipulator (palm and fingers, or the
tool where the robot's body does not hide it) or the object, every other geom hidden.
Hands are rendered with an imagination-only thumb (:data:`IMAGINATION_FINGERS_DEG`),
the palm from :data:`HAND_WRIST_CUT_M` past the wrist (:data:`HAND_WRIST_CUT_BODY`), and
with a morphological closing and opening per posture (:data:`HAND_CLOSING_PX`,
:data:`HAND_OPENING_PX`): the mk3 hand's separated, serrated fingers stand in for the
classic hand's smooth CAD fingers (measured in assets/icub_mjcf/README.md). The acting
hand, and the objects and tools of the trials, are not touched.

Compute returns, edges write: :func:`imagine` returns the views (masks and
descriptors); :func:`write_imagination` writes PNG masks, views tables and the contact
sheet.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

import cv2
import mujoco
import numpy as np

from ..config import MAX_VIEWS
from ..core.errors import ConfigError, FeatureError, RenderError
from ..core.names import MANIPULATORS, OBJECTS, POSTURES
from ..models import eye
from ..models.catalog import ToolCatalog
from ..models.postures import ARM_HOME_DEG, ARM_JOINTS, NECK_JOINTS
from ..sim.scene import EYE_CAMERA, ROBOT, TABLE_Z, Scene, build_scene
from . import features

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
#: Views per tool and object in the published data (docs/reference.md section 4), at least 12.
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

#: Imagination-only finger joints of the mk3 hand [deg], replacing the acting posture's
#: thumb: opposition 25 and no rotation lay the mk3 thumb along the index, as the
#: classic hand's thumb (j8 10, j9 55, j10 33) lies in its CAD imagination; the finger
#: adduction stays closed (j7 0). Measured against the published means
#: (assets/icub_mjcf/README.md); the trials never use these.
IMAGINATION_FINGERS_DEG: dict[str, float] = {
    "l_hand_thumb_rotation_joint": 0.0,
    "l_hand_metacarpus_joint": 25.0,
    "l_hand_index_adduction_joint": 0.0,
}
#: The hand silhouette starts this far from the wrist [m], along the fingers (x of the
#: ``l_hand`` frame, whose origin is the wrist), on the palm only
#: (:data:`HAND_WRIST_CUT_BODY`): the mk3 palm's wrist block (a narrow stub below the
#: palm as the eye sees it) is left out of the mask, as the classic hand's CAD imagination
#: shows the hand, not the wrist. Each hand pixel's point comes from a depth render of the
#: same view. 0 keeps the whole palm. Measured with the closing (assets/icub_mjcf/README.md:
#: palm-only cuts of 25-32.5 mm keep 15 of 15 hand means and give the same network
#: downstream; at 25 mm the bent hand's eccentricity sits on the tolerance, 0.050 from the
#: published mean, at 30 mm 0.043). Until the third round the cut applied to the thumb
#: too, at 25 mm.
HAND_WRIST_CUT_M = 0.030
#: The body the wrist cut applies to: the palm, which carries the wrist block. The thumb
#: (its metacarpus lies over the palm's lower part, in front of it as the eye sees the
#: hand) stays whole: cut with the palm, it left a notch between the palm's remaining strip
#: and the thumb in 5 of the 15 straight views (convexity 0.70-0.76 against the real
#: 0.84-0.87), which put those straight views among the arched and bent ones in the
#: network's space and the real rake's views beside the straight hand (measured in the
#: README: the sim-hand-trained network's real rake draw 0.85 -> 1.00, accuracy on the
#: real tools 51.6% -> 52.7%). Cutting the thumb's metacarpus too: 13 of 15 means, rake 0.54.
HAND_WRIST_CUT_BODY = "l_hand_palm_link"
#: Diameters of the elliptic closing, then opening, applied to each posture's hand masks
#: at 240 px image height [px] (scaled with the height). The closing merges the mk3
#: fingers' gaps and serrations into the smooth outline of the classic hand's CAD
#: fingers; how wide those gaps are depends on the posture: the straight hand's extended
#: fingers show gaps side by side (closings of 5-11 px leave its convexity 0.06-0.19
#: under the published 0.86), while the bent hand's L and the arched hand's claw are real
#: concavities, which closings of 9 px or more fill (bent compactness +0.05..+0.13 and
#: convexity up to +0.10 over the published). So each posture has its own: of the closings that keep the
#: posture's five published means within 0.05, the one that brings its 12 descriptor
#: means (the network's inputs) nearest the real hand views' (rms distance in the real
#: hands' pooled sd: straight 0.64, arched 0.44, bent 0.52). No opening: it trimmed the
#: thin slivers the thumb's cut left (third round: the thumb is not cut), and 5 px costs
#: the straight hand 0.13 of that rms. Measured over cuts 25-32.5 mm and closings 3-25 px
#: (assets/icub_mjcf/README.md); one closing for all postures keeps at most 13 of 15 means.
#: Until the third round: 17 px then an opening of 5 px for every posture.
HAND_CLOSING_PX: dict[str, int] = {"straight": 21, "arched": 9, "bent": 7}
HAND_OPENING_PX: dict[str, int] = {"straight": 0, "arched": 0, "bent": 0}
#: A tool's silhouette is the tool alone. True adds the fist that holds it: measured, 10
#: instead of 7 of the 25 tool and object means within one published sd, but the stick's
#: convexity drops from 0.87 to 0.71 (below every hand's) and the hand-trained draw
#: selection turns to stick 0.69, hook 0.00, rake 0.00 (measured success 0, 0.9, 1). With
#: today's hands and a 15 px closing: tools 10 of 15 means, HT draw 0.44, 0.12, 0.00.
#: Re-measured with the clear-of-body pool (assets/icub_mjcf/README.md, issue 7): in every
#: view the fist clips all the toward-the-eye views (9-21 of 39 fail); only over the table
#: (those views with the fist, the toward-the-eye ones the tool alone), closing 0 px, share
#: 0.4 gives 23 of 25 means at seed 0 (21 at the paper's seed) but HT draw 0.85, 0.62, 0.62
#: (measured 0.25, 0.80, 0.90) and accuracy 56.5% under the action-only 57.7%; the other
#: variants (closings 0-61 px, shares 0.25-0.75): 15-22 of 25, accuracy 53.3-57.4%, and
#: never every draw within 0.25 of the measured. So it stays off.
TOOL_WITH_HAND = False
#: With TOOL_WITH_HAND, the closing of the fist-and-tool mask [px at 240 px height] (the
#: camera segmentation merging fist and shaft into one blob). Measured with today's
#: hands: 0-31 px give 7-9 of the 15 tool means, 121 px 10 (17 of 25 with the objects),
#: but the hand-trained network then selects no tool for draw on the simulated tools
#: (stick 0.23, hook 0.00, rake 0.00) and its accuracy falls below the action-only
#: baseline (52.1% against 52.6%), so it stays off (assets/icub_mjcf/README.md).
TOOL_CLOSING_PX = 0
#: The robot's body (the fist over the handle, the arm) hides the parts of a held tool
#: behind it, as in the eye's camera image the tool was segmented from.
TOOL_OCCLUDED_BY_ROBOT = True
#: Tool views held up toward the eye (TOOL_TOWARD_EYE_POSES): the shaft points within
#: this angle of the left eye [deg] (``tool_line_of_sight``; 0 is straight at it), no part
#: of the tool nearer it than TOOL_EYE_CLEARANCE_M [m]. Why: the real tools' silhouettes
#: are about 1:5 (stick eccentricity 0.20 +- 0.07) where ours, held over the table, are
#: 1:18 (0.055); a 31 cm shaft looks 1:5 only within about 20 deg of the line of sight,
#: and the arm reaches that only pointing the tool back at the eye (pointing it away,
#: no pose of the joint ranges comes within 61 deg). Seen so, the near working end is
#: the wide end of a wedge, as the real silhouettes are wedges (stick squareness 0.54).
#: Measured 13-20 deg off the line of sight (13 views each, the tool alone): stick
#: eccentricity 0.23 +- 0.08, circularity 0.23, squareness 0.63; rake 5 of 5 means
#: within one sd; the hook's compactness 0.40 (real 0.21); 23-40 deg off, the stick
#: stays 1:13 (eccentricity 0.07). Most of those 13-20 deg poses held the tool through
#: the robot's chest (TOOL_TOWARD_EYE_POSES); clear of the body, the arm brings the
#: shaft no nearer than 19 deg, the stick 1:9 (eccentricity 0.08).
TOOL_TOWARD_EYE_DEG = 25.0
TOOL_EYE_CLEARANCE_M = 0.10
#: Of a tool's views, the share held over the table as in the trials (rounded half to
#: even: 8 of 13); the others are held toward the eye (TOOL_TOWARD_EYE_POSES). The
#: toward views bring the tools' means closer to the real ones, but the hand-trained
#: network sees most of them as the straight hand (a draw that fails), so this share is
#: what keeps its draw selection near the simulator's measured draw success (stick
#: 0.25, hook 0.80, rake 0.90 in the paper run). Measured on a copy of the paper run
#: with today's pool (clear of the robot's body), the paper's seed: tools and objects'
#: means within one published sd of 25; HT draw stick, hook, rake; 100% hand / 100%
#: tool accuracy against the action-only 57.7%: share 0.25: 18, 0.77, 1.00, 1.00, 58.2%;
#: 0.4: 19, 0.62, 1.00, 1.00, 58.4%; 0.5: 18, 0.54, 1.00, 1.00, 58.5%; **0.6: 18, 0.38,
#: 1.00, 1.00, 58.8%** (the one share with every draw within 0.25 of the measured);
#: 0.75: 17, 0.23, 1.00, 1.00, 59.0%. With the former pool (20 of its 24 poses put the
#: tool into the chest, see TOOL_TOWARD_EYE_POSES) share 0.5 gave 21 of 25 and 0.23,
#: 0.69, 0.85, 58.4%; with its first version (any image direction), measured on an older
#: tree against the action-only 54.5%: 0.25: 13 of 15 tool means, 0.23, 0.31, 0.38; 0.6:
#: 8, 0.08, 0.69, 0.62. Over the table only (the plan of session 3): 0.00, 1.00, 1.00.
TOOL_OVER_TABLE_SHARE = 0.6
#: Arm poses [deg] (ARM_JOINTS order) of the tool views held toward the eye, from
#: ``python benchmarks/tool_view_poses.py --left-or-below --clear-of-body --count 12``
#: with seeds 2017 and 2018 (12 poses each, in that order): a seeded search of the
#: joint space kept by geometry alone (never by descriptors): the stick's shaft within
#: TOOL_TOWARD_EYE_DEG of the eye, no part nearer than TOOL_EYE_CLEARANCE_M; with the
#: head gazing at it, each of stick, rake and hook whole in the image (also where the
#: robot's body hides it) and clear of the robot's body (:func:`tool_in_robot` 0); the
#: working end seen left of the fist when the shaft runs across the image, below it when
#: it runs up and down: the side where every real tool view has its wide end (the
#: stick's horizontal views nu30 +0.08..+0.33, its vertical ones nu03 -0.07..-0.12).
#: 24 kept of 5.39 M poses drawn (91,308 aimed at the eye; 23 and 27 min, the two seeds
#: run at once). All lie at 19-25 deg from the eye, the fist out beside the head
#: (shoulder yaw -37..-6): per pose the stick's eccentricity 0.10-0.14 (real 0.20 +-
#: 0.07), the hook's convexity 0.68-0.89 (real 0.59 +- 0.17). The former pool (same search without ``--clear-of-body``: 24 of 1.06
#: M drawn) reached 13 deg, but 20 of its 24 poses held the shaft up along the chest
#: with its end at the chin, 2.6-7.0 cm inside the robot's chest or neck: the body's
#: own outline then cut the tool into the squat wedges that gave 22 of 25 means (21 at
#: the paper's seed); the visible share of each tool was 0.14-0.83 in those 20 poses,
#: 0.95-0.99 in the other 4 (which this pool keeps).
#: The table lives in package data (:data:`TOOL_TOWARD_EYE_POSES_FILE`, hashed into the
#: views' :func:`fingerprint`), with each pose's shaft angle to the eye and nearest distance.
TOOL_TOWARD_EYE_POSES_FILE = "tool_toward_eye_poses.csv"


def _toward_eye_poses() -> tuple[tuple[float, ...], ...]:
    """The arm poses of :data:`TOOL_TOWARD_EYE_POSES_FILE`, in ARM_JOINTS order [deg]."""
    from ..models.assets import data_rows

    return tuple(tuple(float(r[j]) for j in ARM_JOINTS) for r in data_rows(TOOL_TOWARD_EYE_POSES_FILE))


#: The poses of the tool views held toward the eye (see TOOL_TOWARD_EYE_POSES_FILE).
TOOL_TOWARD_EYE_POSES: tuple[tuple[float, ...], ...] = _toward_eye_poses()
#: Objects the imagination shows lying on their side, with the height of their axis
#: over the table [m] (their widest radius). The published pear silhouettes
#: (eccentricity 0.70 +- 0.10, circularity 0.63) are those of a pear lying down: seen
#: upright from the eye it is nearly round (0.92, 0.82), lying down 0.80 and 0.71, and
#: all five of its descriptor means come within one published sd (assets README). The
#: trials keep the pear standing (their calibrated physics); only its views lie.
OBJECTS_LYING: dict[str, float] = {"pear": 0.031}
#: Neck limits for the gaze at tools and objects [deg] (pitch, yaw), within V2_5's.
_NECK_PITCH = (-40.0, 30.0)
_NECK_YAW = (-55.0, 55.0)
#: Eyes tilt range [deg] (iKin's eye chain).
_EYE_TILT = (-35.0, 15.0)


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


@dataclass(frozen=True)
class Gaze:
    """Head joints of one view [deg]: neck (pitch, roll, yaw) and eyes tilt."""

    neck_deg: tuple[float, float, float] = eye.LOGGED_NECK_DEG
    tilt_deg: float = 0.0


def _eye_error(gaze: np.ndarray, target: np.ndarray) -> np.ndarray:
    pitch, yaw, tilt = gaze
    h = eye.left_eye_pose(neck_deg=(pitch, 0.0, yaw), eyes_deg=(tilt, 0.0, 0.0))
    p = h[:3, :3].T @ (target - h[:3, 3])  # the target in the eye frame
    return p[:2] / max(p[2], 1e-6)  # normalised image coordinates


def gaze_at(target, iterations: int = 10) -> Gaze:
    """The head joints that put ``target`` (root frame [m]) on the left eye's optical axis.

    Like the iCub's gaze controller, the neck turns first (pitch and yaw, roll 0) and the
    eyes tilt for what the neck's range leaves (version and vergence stay 0): damped
    Gauss-Newton on iKin's eye chain within the neck and eye limits.
    """
    target = np.asarray(target, dtype=float)
    g = np.array([eye.LOGGED_NECK_DEG[0], eye.LOGGED_NECK_DEG[2], 0.0])
    lo, hi = np.array([_NECK_PITCH[0], _NECK_YAW[0], _EYE_TILT[0]]), np.array(
        [_NECK_PITCH[1], _NECK_YAW[1], _EYE_TILT[1]])
    for free in ((0, 1), (1, 2)):  # the neck first, then yaw with the eyes' tilt
        for _ in range(iterations):
            e = _eye_error(g, target)
            jac = np.zeros((2, len(free)))
            for k, i in enumerate(free):
                step = np.zeros(3)
                step[i] = 1e-3
                jac[:, k] = (_eye_error(g + step, target) - e) / 1e-3
            g[list(free)] -= np.linalg.lstsq(jac, e, rcond=None)[0]
            g = np.clip(g, lo, hi)
    return Gaze((float(g[0]), 0.0, float(g[1])), float(g[2]))


@dataclass
class RenderedView:
    shape: str
    view: int
    mask: np.ndarray | None
    descriptors: dict[str, float] | None
    error: str | None
    label: str = ""


class Imaginer:
    """Renders the silhouettes of one shape from the left eye. Makes its own EGL context."""

    def __init__(self, shape: str, width: int = 320, height: int = 240,
                 catalog: ToolCatalog | None = None):
        catalog = catalog or ToolCatalog.builtin()
        catalog.check_shape(shape)
        if width < 16 or height < 16 or width > 4096 or height > 4096:
            raise ConfigError(f"image size must be within 16..4096 px, got {width}x{height}")
        self.shape = shape
        self.is_object = shape in OBJECTS
        self.is_hand = shape in POSTURES
        self.scene: Scene = build_scene(
            MANIPULATORS["straight"].name if self.is_object else shape,
            shape if self.is_object else None,
            table=self.is_object,
            image_size=(width, height),
            catalog=catalog,
        )
        m = self.scene.model
        self.camera = m.camera(EYE_CAMERA).id
        # the eye's vertical field of view at this image height (fy scales with height)
        m.cam_fovy[self.camera] = eye.fovy_deg(height)
        scale = height / eye.EYE_IMAGE_SIZE[1]
        self.closing = round(HAND_CLOSING_PX[shape] * scale) if self.is_hand else 0
        self.opening = round(HAND_OPENING_PX[shape] * scale) if self.is_hand else 0
        if not (self.is_hand or self.is_object) and TOOL_WITH_HAND:
            self.closing = round(TOOL_CLOSING_PX * scale)
        self._cam_pos0 = m.cam_pos[self.camera].copy()
        self._cam_rot0 = np.zeros(9)
        mujoco.mju_quat2Mat(self._cam_rot0, m.cam_quat[self.camera])
        self._cam_rot0 = self._cam_rot0.reshape(3, 3)
        if self.is_object:
            self.geoms = self.scene.object_silhouette_geoms
        elif self.is_hand or not TOOL_WITH_HAND:
            self.geoms = self.scene.manipulator_geoms
        else:
            self.geoms = np.concatenate([self.scene.tool_geoms, self.scene.hand_geoms])
        hidden = np.ones(m.ngeom, bool)
        hidden[self.geoms] = False
        if not (self.is_hand or self.is_object) and TOOL_OCCLUDED_BY_ROBOT:
            # the robot's own visual geoms stay drawn, in front of the tool where they are
            # (the fist over the handle), but are not part of the silhouette
            hidden[(m.geom_group == 2) & np.isin(m.geom_bodyid, self._robot_bodies())] = False
        m.geom_rgba[hidden, 3] = 0.0  # MuJoCo draws no geom whose alpha is 0
        try:
            self.renderer = mujoco.Renderer(m, height, width)
        except Exception as exc:
            raise RenderError(
                f"cannot open an offscreen renderer ({exc}); set MUJOCO_GL=egl and install "
                "Mesa's EGL (Debian: libegl1 libegl-mesa0 libgl1-mesa-dri)"
            ) from None
        self.renderer.enable_segmentation_rendering()
        self._controller = None

    def _robot_bodies(self) -> np.ndarray:
        m = self.scene.model
        return np.array([b for b in range(m.nbody) if m.body(b).name.startswith(ROBOT)])

    def arm_deg(self, view: View) -> tuple[float, ...]:
        """The arm joints of ``view`` [deg]: its own, or for a held tool the trials' IK
        solution that brings the tool's working point to ``view.effector_xyz``."""
        if view.effector_xyz is None:
            return view.arm_deg
        from ..sim.control import CartesianController, tool_rotation

        sc = self.scene
        sc.set_posture()
        if self._controller is None:
            self._controller = CartesianController(sc, rotation=tool_rotation())
        self._controller.reset()
        self._controller.settle(view.effector_xyz, iterations=60)
        q = self._controller.configuration.q
        return tuple(float(np.degrees(q[sc.joint_qpos_adr(j)])) for j in ARM_JOINTS)

    def _centre(self) -> np.ndarray:
        d, m = self.scene.data, self.scene.model
        w = m.geom_rbound[self.geoms] + 1e-9
        return (d.geom_xpos[self.geoms] * w[:, None]).sum(0) / w.sum()

    def _set_eye_tilt(self, tilt_deg: float) -> None:
        """Turn the eye camera on the head by the eyes' tilt (iKin's eye chain)."""
        m = self.scene.model
        flip = np.diag([1.0, -1.0, -1.0])  # iKin eye frame <-> MuJoCo camera frame
        e0 = eye.left_eye_pose(eyes_deg=(0.0, 0.0, 0.0))
        e1 = eye.left_eye_pose(eyes_deg=(tilt_deg, 0.0, 0.0))
        delta = np.linalg.inv(e0) @ e1  # the eye's motion, in its own frame
        rot = self._cam_rot0 @ flip @ delta[:3, :3] @ flip
        m.cam_pos[self.camera] = self._cam_pos0 + self._cam_rot0 @ flip @ delta[:3, 3]
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, rot.reshape(-1))
        m.cam_quat[self.camera] = quat

    def pose(self, view: View) -> Gaze:
        """Put the scene at ``view``, the head at the logged joints (hands) or gazing at
        the shape (tools, objects); returns the head joints used."""
        sc = self.scene
        arm = self.arm_deg(view)
        sc.set_posture(arm_deg=arm, neck_deg=eye.LOGGED_NECK_DEG)
        if self.is_object:
            self._place_object(view)
        gaze = Gaze(eye.LOGGED_NECK_DEG) if self.is_hand else gaze_at(self._centre())
        self._set_eye_tilt(gaze.tilt_deg)
        sc.set_posture(arm_deg=arm, neck_deg=gaze.neck_deg)
        if self.is_hand:
            sc.set_joint_targets({j: np.radians(v) for j, v in IMAGINATION_FINGERS_DEG.items()})
        if self.is_object:
            self._place_object(view)
        else:
            mujoco.mj_forward(sc.model, sc.data)
        return gaze

    def _place_object(self, view: View) -> None:
        """The object on the table at the view's place and yaw; lying on its side when
        :data:`OBJECTS_LYING` says so (its axis horizontal, its widest section on the table)."""
        sc = self.scene
        sc.place_object(*view.object_xy, view.object_yaw)
        if self.shape not in OBJECTS_LYING:
            return
        adr = sc.object_qpos_adr()
        yaw = np.array([np.cos(view.object_yaw / 2), 0.0, 0.0, np.sin(view.object_yaw / 2)])
        side = np.array([np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0])  # 90 deg about x
        quat = np.zeros(4)
        mujoco.mju_mulQuat(quat, yaw, side)
        sc.data.qpos[adr + 2] = TABLE_Z + OBJECTS_LYING[self.shape]
        sc.data.qpos[adr + 3 : adr + 7] = quat
        mujoco.mj_forward(sc.model, sc.data)

    def render(self, view: View) -> np.ndarray:
        """The binary mask of one view, as the left eye sees it."""
        self.pose(view)
        self.renderer.update_scene(self.scene.data, camera=self.camera)
        seg = self.renderer.render()
        mask = np.isin(seg[..., 0], self.geoms) & (seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM))
        if self.is_hand and HAND_WRIST_CUT_M > 0 and mask.any():
            palm = mask & np.isin(seg[..., 0], self._cut_geoms())
            mask &= ~(palm & (self._hand_x() < HAND_WRIST_CUT_M))
        return self.smooth(mask)

    def _cut_geoms(self) -> np.ndarray:
        """The silhouette's geoms the wrist cut applies to (:data:`HAND_WRIST_CUT_BODY`)."""
        m = self.scene.model
        body = m.body(f"{ROBOT}{HAND_WRIST_CUT_BODY}").id
        return self.geoms[m.geom_bodyid[self.geoms] == body]

    def _hand_x(self) -> np.ndarray:
        """Per pixel, how far along the fingers from the wrist its surface point is [m]
        (x in the ``l_hand`` frame), from a depth render of the current view."""
        r, m, d = self.renderer, self.scene.model, self.scene.data
        r.disable_segmentation_rendering()
        r.enable_depth_rendering()
        try:
            r.update_scene(d, camera=self.camera)
            depth = r.render()
        finally:
            r.disable_depth_rendering()
            r.enable_segmentation_rendering()
        h, w = depth.shape
        f = h / 2.0 / np.tan(np.radians(m.cam_fovy[self.camera]) / 2.0)
        u = (np.arange(w) + 0.5 - w / 2.0) / f
        v = -(np.arange(h) + 0.5 - h / 2.0) / f
        # the camera frame (MuJoCo: looking along -z, +y up) to the root frame, then l_hand
        cam = np.stack([u[None, :] * depth, v[:, None] * depth, -depth], axis=-1)
        world = cam @ d.cam_xmat[self.camera].reshape(3, 3).T + d.cam_xpos[self.camera]
        hand = m.body(f"{ROBOT}l_hand").id
        return (world - d.xpos[hand]) @ d.xmat[hand].reshape(3, 3)[:, 0]

    def smooth(self, mask: np.ndarray) -> np.ndarray:
        """The posture's closing and opening (:data:`HAND_CLOSING_PX`, :data:`HAND_OPENING_PX`), a
        fist-held tool's closing (:data:`TOOL_CLOSING_PX`); other shapes as they are."""
        if not mask.any():
            return mask
        pad = max(self.closing, self.opening)
        # padded, so that the closing's erosion does not take the image border for the
        # silhouette (OpenCV's default border would glue a near-border hand to the edge)
        out = cv2.copyMakeBorder(mask.astype(np.uint8), pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=0)
        for size, op in ((self.closing, cv2.MORPH_CLOSE), (self.opening, cv2.MORPH_OPEN)):
            if size > 1:
                out = cv2.morphologyEx(out, op, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size)))
        return out[pad:pad + mask.shape[0], pad:pad + mask.shape[1]] > 0

    def views(self, plan: list[View]) -> Iterator[RenderedView]:
        for view in plan:
            mask = self.render(view)
            try:
                if not mask.any():
                    raise FeatureError("empty silhouette (the shape is out of view)")
                if features.touches_border(mask):
                    raise FeatureError("silhouette clipped by the image border")
                yield RenderedView(self.shape, view.index, mask, features.describe(mask), None, view.label)
            except FeatureError as exc:
                yield RenderedView(self.shape, view.index, mask, None, str(exc), view.label)

    def close(self) -> None:
        self.renderer.close()


@dataclass
class Imagination:
    """What :func:`imagine` computed: every rendered view, in shape then view order."""

    views: list[RenderedView] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def rows(self) -> list[dict]:
        """One row per described view: shape, view and the 13 descriptors."""
        return [{"shape": v.shape, "view": v.view, **v.descriptors} for v in self.views if v.error is None]

    @property
    def failures(self) -> list[tuple[str, int, str]]:
        """(shape, view, reason) of every view that could not be described."""
        return [(v.shape, v.view, v.error) for v in self.views if v.error is not None]

    @property
    def counts(self) -> dict[str, int]:
        """Views rendered per shape."""
        out: dict[str, int] = {}
        for v in self.views:
            out[v.shape] = out.get(v.shape, 0) + 1
        return out


#: Kept for callers of the former name.
ImaginationSummary = Imagination


def imagine(
    shapes: list[str],
    n_views: int | str = PUBLISHED,
    size: tuple[int, int] = eye.EYE_IMAGE_SIZE,
    seed: int = 0,
    progress: bool = True,
    catalog: ToolCatalog | None = None,
) -> Imagination:
    """Render and describe the views of every shape (``n_views``: a count or "published";
    ``catalog``: the run's manipulators, default the built-in ones).

    Names and the view count are checked before anything renders. Writes nothing: see
    :func:`write_imagination`.
    """
    catalog = catalog or ToolCatalog.builtin()
    import time

    from ..core.progress import Progress

    for shape in shapes:
        catalog.check_shape(shape)
    check_views(n_views)
    start = time.perf_counter()
    plans = {shape: view_plan(shape, n_views, seed, catalog) for shape in dict.fromkeys(shapes)}
    result = Imagination()
    bar = Progress(sum(map(len, plans.values())), "imagine", "view", enabled=progress)
    for shape, plan in plans.items():
        imaginer = Imaginer(shape, *size, catalog=catalog)
        try:
            for rv in imaginer.views(plan):
                result.views.append(rv)
                bar.update(1, {"failed": len(result.failures)})
        finally:
            imaginer.close()
    bar.close()
    result.seconds = time.perf_counter() - start
    return result


#: The package's modules whose code decides what a view looks like (the scene, the
#: robot's pose and eye, the props, the masks and their descriptors).
_VIEW_MODULES = ("vision", "sim", "models", "core/names")


def fingerprint() -> str:
    """What decides the views beyond a config (:func:`assets.fingerprint` of
    :data:`_VIEW_MODULES` and the process's numerics): a run's views are rendered again when it changes, so a
    simulator change is never hidden behind views made before it."""
    from ..models.assets import fingerprint as digest

    return digest(_VIEW_MODULES, ("mujoco", "icub-models"), data=(TOOL_TOWARD_EYE_POSES_FILE,),
                  numerics=True)


def write_imagination(result: Imagination, out_dir) -> None:
    """Write ``<shape>/NNN.png`` (binary masks, 0/255), ``views.parquet`` and ``views.csv``
    (one row per good view), ``view_errors.csv`` when a view failed, ``contact_sheet.png``
    (each tile cut to its silhouette: hands span about 90 px of the eye's 320x240).
    """
    from pathlib import Path

    from ..analysis.figures import contact_sheet
    from ..core.io import atomic_write_bytes, make_dirs, writing
    from ..storage.rundir import ViewsDir
    from ..storage.schema import views_table, write_views

    out = out_dir if isinstance(out_dir, ViewsDir) else ViewsDir(Path(out_dir))
    sheet: dict[str, list] = {}
    for rv in result.views:
        png_path = out.png(rv.shape, rv.view)
        make_dirs(png_path.parent)
        _, png = cv2.imencode(".png", rv.mask.astype(np.uint8) * 255)
        atomic_write_bytes(png_path, png.tobytes())
        sheet.setdefault(rv.shape, []).append(None if rv.error else rv.mask)
    write_views(views_table(result.rows), out)
    errors_csv = out.errors
    if result.failures:
        text = "shape,view,reason\n" + "".join(f"{s},{v},{r}\n" for s, v, r in result.failures)
        atomic_write_bytes(errors_csv, text.encode())
    else:
        with writing(errors_csv):  # a stale list of failures must not stay
            errors_csv.unlink(missing_ok=True)
    contact_sheet(sheet, out.contact_sheet, crop=True)


__all__ = [
    "PUBLISHED", "PUBLISHED_VIEWS", "View", "view_plan", "Imaginer", "Imagination", "imagine",
    "write_imagination", "gaze_at", "Gaze", "NECK_JOINTS", "TABLE_Z",
]
