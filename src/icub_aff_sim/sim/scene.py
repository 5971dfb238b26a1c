"""Compose one MuJoCo scene with dm_control's PyMJCF: table, iCub, manipulator, object.

The world frame of every scene is the iCub root frame (docs/reference.md section 1): origin at
the waist, x backward, y to the robot's right, z up; objects in front have x < 0.
Keyframes of attached models are not remapped by PyMJCF, so postures are set by joint
name (:meth:`Scene.set_posture`), never through the robot's own keys.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import cache

import mujoco
import numpy as np
from dm_control import mjcf

from ..config import PhysicsConfig
from ..core.errors import AssetError, ConfigError
from ..core.names import OBJECTS, object_kind
from ..models import assets
from ..models.catalog import ToolCatalog
from ..models.postures import (
    ARM_HOME_DEG,
    ARM_JOINTS,
    FINGER_JOINTS,
    NECK_HOME_DEG,
    NECK_JOINTS,
    TORSO_JOINTS,
    hand_posture,
)

#: Height of the table top in the root frame [m]. Not published; docs/reference.md section 1
#: puts it 0.15-0.18 m below the waist (the safety floor z >= -0.13 m sits 3 cm above it).
TABLE_Z = -0.16
#: Table top extent in the root frame [m]: 1.2 m out from the robot, whose waist it meets
#: (the iCub stands at the table; its torso, 5 cm from the root to its front, is not a
#: collision body here), and 1.4 m across, 1 m of it on the left arm's side. Not published;
#: bounded below by the real robot's own data: its tool trials put objects as far out as
#: x = -1.01 and as far left as y = -0.63 (published tool_exp positions), and moved them
#: up to 61 cm (hook), 55 cm (stick). On a smaller table, pears that a hand or a tool knocks
#: onto their side and then draws or taps fast roll off it, displacements the real robot's
#: tools also made (docs/calibration/objects.md).
TABLE_X = (-1.25, -0.05)
TABLE_Y = (-1.00, 0.40)
TABLE_THICKNESS = 0.04
#: The table's cover, a dark cloth (docs/reference.md section 2): in the 2016 dataset's photo a
#: thick black napped fabric laid over the table, draping softly over its edge. Given as the
#: table geom's (sliding, torsional, rolling) friction; MuJoCo takes each coefficient of a
#: contact as the larger of its two geoms' and its dimension as the larger condim, so every
#: object on the table meets the cloth's rolling resistance while hands and tools meet the
#: objects with their own (condim 4: no rolling).
#: Rolling: a body pressed into a pile rolls out of its own dent, a resisting torque of the
#: normal force times a lever arm (MuJoCo's rolling coefficient [m]). As a lever over the
#: radius (the rolling-resistance coefficient), billiard cloth stretched over slate gives
#: 0.005-0.015 and a golf green's pile 0.07-0.10 (the Stimpmeter: a ball at 1.83 m/s rolls
#: 2.4-3.6 m); a thick napped cloth is the pile's kind. 2 mm is 0.10 of the 2 cm
#: table-tennis ball's radius, 0.09 of the lemon's, 0.065 of the pear's: a table-tennis ball
#: struck to 0.5 m/s stops after about 9 cm (tests/sim/test_cloth.py). Its range of
#: validity is the objects' (2-3.4 cm radii, 3-60 g); measured with it, and with 1 mm and
#: none, in docs/calibration/contacts.md. Torsional: 5 mm, about a contact patch's radius
#: on cloth; sliding 0.5, the objects' floor.
TABLE_CLOTH_FRICTION = (0.5, 0.005, 0.002)

#: How slowly a resting object must move to fall asleep (``build_scene(sleep=True)``): MuJoCo's
#: default, each dof's speed weighted by its length scale below 1 mm/s for 10 steps in a row.
#: A hand or a tool that then touches it wakes it in the same step. Awake, a settled pear,
#: ylego, lemon or wball moves less than a micrometre in 5 s on the cloth: sleep freezes
#: nothing that would have moved.
SLEEP_TOLERANCE = 1e-3

ROBOT = "icub/"  # prefix PyMJCF gives the robot's names
#: The object's joints (after its prefix, e.g. "pear/x/"): slides along the root frame's
#: x, y and z, then a ball joint (build_scene says why not a free joint).
OBJECT_JOINTS = ("/x/", "/y/", "/z/", "/rotation/")
#: The robot's left eye camera (on the head; iKin's eye chain, icub_aff_sim.eye): what
#: the robot sees. Every imagination view is rendered from it.
EYE_CAMERA = ROBOT + "eye"
#: An optional camera above the table (``build_scene(..., overview_camera=True)``).
OVERVIEW_CAMERA = "overview"
#: A compliant grasp's damping as a fraction of critical, and the tool's moment of inertia
#: about the grip it is computed with [kg m^2] (0.1 kg about 0.1 m from the fist).
GRASP_DAMPING_RATIO = 0.7
GRASP_INERTIA = 0.0015


@cache
def _robot_xml() -> str:
    path = assets.icub_mjcf_dir() / "icub_left_arm.xml"
    if not path.is_file():
        raise AssetError(f"{path} is missing; run `python -m icub_aff_sim.models.robot`")
    return path.read_text()


def _load(path, **kwargs):
    try:
        return mjcf.from_path(str(path), **kwargs)
    except OSError as exc:
        raise AssetError(f"cannot read model {path}: {exc}") from None


def robot_model() -> mjcf.RootElement:
    """A fresh PyMJCF model of the iCub, meshes read from the installed icub-models."""
    # PyMJCF reads mesh files while parsing: point the compiler at icub-models first
    xml = _robot_xml().replace("<compiler ", f'<compiler meshdir="{assets.icub_mesh_dir()}" ', 1)
    return mjcf.from_xml_string(xml, model_dir=str(assets.icub_mjcf_dir()))


@dataclass
class Scene:
    """A compiled scene and the ids a trial or a render needs."""

    physics: mjcf.Physics
    manipulator: str
    object: str | None
    #: the manipulator is a held tool (built in or generated), not a hand posture
    is_tool: bool = False
    #: geom ids of the hand (palm and fingers) and of the held tool
    hand_geoms: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    tool_geoms: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    object_geoms: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    table_geom: int = -1

    @property
    def model(self) -> mujoco.MjModel:
        return self.physics.model.ptr

    @property
    def object_silhouette_geoms(self) -> np.ndarray:
        """The object's geoms a camera segmentation of its colour finds: all but a pear's
        stalk (brown on the green pear; the published pear silhouettes, convexity
        0.92 +- 0.01, show none)."""
        m = self.model
        return np.array([g for g in self.object_geoms
                         if not m.geom(int(g)).name.endswith("/stalk")], int)

    @property
    def data(self) -> mujoco.MjData:
        return self.physics.data.ptr

    def joint_qpos_adr(self, joint: str) -> int:
        return int(self.model.jnt_qposadr[self.model.joint(ROBOT + joint).id])

    def actuator_id(self, joint: str) -> int:
        return int(self.model.actuator(ROBOT + joint).id)

    @property
    def effector_site(self) -> str:
        """Name of the site the actions move: the palm, or the held tool's working point."""
        if self.is_tool:
            return f"{ROBOT}{self.manipulator}/effector"
        return ROBOT + "palm"

    def toucher_geoms(self) -> list[int]:
        """The geoms whose contact with the object counts as a touch: the held tool's, or
        the hand's colliding geoms (every geom of the hand's bodies that collides)."""
        if self.is_tool:
            return self.tool_geoms.tolist()
        m = self.model
        bodies = {m.geom_bodyid[g] for g in self.hand_geoms}
        return [g for g in range(m.ngeom) if m.geom_bodyid[g] in bodies and m.geom_contype[g] != 0]

    @property
    def manipulator_geoms(self) -> np.ndarray:
        """The geoms of the silhouette: the hand, or the tool alone."""
        return self.tool_geoms if self.is_tool else self.hand_geoms

    def set_joint_targets(self, targets_rad: dict[str, float], qpos: bool = True) -> None:
        """Set actuator targets (and, with ``qpos``, the joint angles) by joint name [rad]."""
        d = self.data
        for name, value in targets_rad.items():
            if qpos:
                d.qpos[self.joint_qpos_adr(name)] = value
            d.ctrl[self.actuator_id(name)] = value

    def set_posture(self, arm_deg=ARM_HOME_DEG, neck_deg=NECK_HOME_DEG) -> None:
        """Put the robot at rest: given arm and neck [deg], torso 0, the manipulator's fingers."""
        grip = "grasp" if self.is_tool else self.manipulator
        q = {j: 0.0 for j in TORSO_JOINTS}
        q |= {j: np.radians(v) for j, v in zip(NECK_JOINTS, neck_deg, strict=True)}
        q |= {j: np.radians(v) for j, v in zip(ARM_JOINTS, arm_deg, strict=True)}
        q |= hand_posture(grip).finger_targets()
        self.data.qvel[:] = 0.0
        self.set_joint_targets(q)
        mujoco.mj_forward(self.model, self.data)

    def _object_joint(self) -> int:
        """Id of the object's first joint (its x slide), where its qpos and qvel begin."""
        if self.object is None:
            raise ConfigError("this scene has no object")
        return self.model.joint(self.object + OBJECT_JOINTS[0]).id

    def object_tree(self) -> int:
        """Id of the object's kinematic tree (MuJoCo's unit of sleeping)."""
        return int(self.model.body_treeid[self.model.jnt_bodyid[self._object_joint()]])

    def object_asleep(self) -> bool:
        """Whether the object sleeps (``build_scene(sleep=True)``: at rest, untouched)."""
        return bool(self.data.tree_asleep[self.object_tree()] >= 0)

    def object_qpos_adr(self) -> int:
        return int(self.model.jnt_qposadr[self._object_joint()])

    def place_object(self, x: float, y: float, yaw: float = 0.0) -> None:
        """Put the object on the table at (x, y) in the root frame [m], yaw [rad]."""
        adr = self.object_qpos_adr()
        d = self.data
        d.qpos[adr : adr + 3] = (x, y, TABLE_Z)
        d.qpos[adr + 3 : adr + 7] = (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))
        d.qvel[:] = 0.0
        mujoco.mj_forward(self.model, d)

    def object_centre_of_mass(self) -> np.ndarray:
        """The object's centre of mass (x, y, z) in the root frame [m], as of the last
        kinematics (mj_forward or the last step)."""
        # weighted by today's body masses: MuJoCo's subtree_com divides by the subtree
        # mass of the compiled model, which a trial's mass scaling does not update
        m = self.model
        root = m.jnt_bodyid[self._object_joint()]
        bodies = [b for b in range(m.nbody) if b == root or m.body_parentid[b] == root]
        mass = m.body_mass[bodies]
        return (mass @ self.data.xipos[bodies]) / mass.sum()

    def object_dof_adr(self) -> int:
        """Index of the object's joints in qvel: linear velocity [m/s] (root frame) first,
        then angular (the object's frame) [rad/s]."""
        return int(self.model.jnt_dofadr[self._object_joint()])

    def object_position(self) -> np.ndarray:
        """Object frame position (x, y, z) in the root frame [m]."""
        adr = self.object_qpos_adr()
        return self.data.qpos[adr : adr + 3].copy()


def build_scene(
    manipulator_name: str,
    object_name: str | None = None,
    object_xy: tuple[float, float] = (-0.35, -0.15),
    table: bool = True,
    image_size: tuple[int, int] = (640, 480),
    overview_camera: bool = False,
    grasp_compliance: float = 0.0,
    tool_model: str | os.PathLike | None = None,
    catalog: ToolCatalog | None = None,
    timestep: float = PhysicsConfig.timestep,
    sleep: bool = PhysicsConfig.sleep,
) -> Scene:
    """Compose and compile a scene.

    Args:
        manipulator_name: a hand posture (straight, arched, bent) or a tool (stick, rake, hook).
        object_name: an object of the vocabulary, or None for no object.
        object_xy: where the object stands on the table, root frame [m].
        table: include the table (the hand imagination renders without it).
        image_size: the largest offscreen image (width, height) [px] this scene will render.
        overview_camera: also add :data:`OVERVIEW_CAMERA` above the table (not the robot's
            view; the robot's left eye is always there as :data:`EYE_CAMERA`).
        grasp_compliance: how a held tool gives under load [rad/(N m)]: 0 welds it to the
            hand; above 0 it turns in the fist about the vertical and the horizontal
            normal to the shaft, on springs of stiffness 1 / compliance (GRASP_DAMPING_RATIO).
        tool_model: the held tool's MJCF file; default: assets/tools/<name>.xml for a
            built-in tool, the run's RUN/assets/tools/<name>.xml for a family tool.
        catalog: the run's manipulators (default: the built-in ones).
        timestep: the physics step [s] (config.PhysicsConfig: 2 ms unless a config says).
        sleep: let a resting object sleep (:data:`SLEEP_TOLERANCE`) until a hand or a tool
            touches it.
    """
    catalog = catalog or ToolCatalog.builtin()
    man = catalog.manipulator(manipulator_name)
    if object_name is not None:
        object_kind(object_name)
    arena = mjcf.RootElement(model="scene")
    # implicitfast: the full implicit integrator's derivatives of the Coriolis terms cost
    # 40% of a trial's step here (30 dofs); the object's joints (below) keep it stable
    arena.option.integrator = "implicitfast"
    arena.option.cone = "elliptic"
    arena.option.noslip_iterations = 0
    getattr(arena.visual, "global").offwidth = max(640, image_size[0])
    getattr(arena.visual, "global").offheight = max(480, image_size[1])
    arena.visual.headlight.ambient = (0.4, 0.4, 0.4)
    arena.worldbody.add("light", pos=(-0.4, 0.0, 1.5), dir=(0, 0, -1), directional=True)

    robot = robot_model()
    if robot.find("camera", "eye") is None:
        raise AssetError("the iCub model lacks the eye camera; run `python -m icub_aff_sim.models.robot`")
    if man.is_tool:
        mount = robot.find("site", "tool_mount")
        if tool_model is None and man.family:
            tool_model = catalog.model_path(man.name)
        frame = mount.attach(_load(tool_model or assets.tools_dir() / f"{man.name}.xml"))
        if grasp_compliance > 0:
            k = 1.0 / grasp_compliance
            damping = 2.0 * GRASP_DAMPING_RATIO * np.sqrt(k * GRASP_INERTIA)
            # tool frame while acting: -y is up, x the horizontal normal to the shaft (z)
            for name, axis in (("grasp_yaw", (0, 1, 0)), ("grasp_tilt", (1, 0, 0))):
                frame.add("joint", name=name, type="hinge", axis=axis, stiffness=k,
                          damping=damping, armature=1e-4, limited=False)
    arena.attach(robot)
    # after the attach: PyMJCF gives the attached robot file's option precedence
    arena.option.timestep = timestep
    # MuJoCo's sleeping: a tree without actuators (the object) whose every dof moves slower
    # than the tolerance for a few steps is frozen and skipped (its collisions with the
    # table, its constraint rows) until an awake body touches it. The robot's tree has
    # actuators and never sleeps.
    arena.option.flag.sleep = "enable" if sleep else "disable"
    arena.option.sleep_tolerance = SLEEP_TOLERANCE

    if table:
        cx, cy = np.mean(TABLE_X), np.mean(TABLE_Y)
        half = ((TABLE_X[1] - TABLE_X[0]) / 2, (TABLE_Y[1] - TABLE_Y[0]) / 2, TABLE_THICKNESS / 2)
        arena.worldbody.add(
            "geom", name="table", type="box", size=half,
            pos=(cx, cy, TABLE_Z - TABLE_THICKNESS / 2), rgba=(0.45, 0.35, 0.25, 1),
            contype=1, conaffinity=3, condim=6, friction=TABLE_CLOTH_FRICTION, group=1,
        )
    if object_name is not None:
        obj = _load(assets.objects_dir() / f"{object_name}.xml")
        frame = arena.attach(obj)
        # a free joint's motion, qpos (position, quaternion) and qvel (linear velocity in
        # the root frame, angular in the object's) as three slides and a ball: MuJoCo's
        # implicitfast integrator gives a free body a gyroscopic solve of its own, which
        # throws light objects spinning on the table off it (BADQACC; docs/physics-cost.md).
        # qpos is the object's position in the root frame, as a free joint's: each slide's
        # reference (its qpos0) is where the frame puts the object at build.
        frame.pos = (object_xy[0], object_xy[1], TABLE_Z)
        for name, axis, ref in zip(OBJECT_JOINTS[:3], np.eye(3), frame.pos, strict=True):
            frame.add("joint", name=name.strip("/"), type="slide", axis=axis, ref=ref,
                      limited=False)
        frame.add("joint", name=OBJECT_JOINTS[3].strip("/"), type="ball", limited=False)
    if overview_camera:
        # not the robot's view: a camera above the table, for a person watching a trial
        arena.worldbody.add("camera", name=OVERVIEW_CAMERA, pos=(-0.35, -0.15, TABLE_Z + 0.6),
                            xyaxes=(0, 1, 0, -1, 0, 0), fovy=45)

    try:
        physics = mjcf.Physics.from_mjcf_model(arena)
    except Exception as exc:  # dm_control wraps MuJoCo's compile errors in several types
        raise AssetError(f"cannot compile the scene {manipulator_name}/{object_name}: {exc}") from None
    m = physics.model.ptr
    body_names = [m.body(i).name for i in range(m.nbody)]
    hand_bodies = {i for i, n in enumerate(body_names) if n.startswith(ROBOT + "l_hand_")}
    tool_bodies = {i for i, n in enumerate(body_names) if man.is_tool and n.startswith(f"{ROBOT}{man.name}/")}
    obj_bodies = {i for i, n in enumerate(body_names) if object_name and n.startswith(f"{object_name}/")}

    def geoms_of(bodies: set[int], visual_only: bool) -> np.ndarray:
        ids = [g for g in range(m.ngeom) if m.geom_bodyid[g] in bodies]
        if visual_only:
            ids = [g for g in ids if m.geom_group[g] <= 2]
        return np.array(ids, dtype=int)

    scene = Scene(
        physics=physics,
        manipulator=man.name,
        object=object_name,
        is_tool=man.is_tool,
        hand_geoms=geoms_of(hand_bodies, True),
        tool_geoms=geoms_of(tool_bodies, True),
        object_geoms=geoms_of(obj_bodies, True),
        table_geom=m.geom("table").id if table else -1,
    )
    scene.set_posture()
    return scene


def known_objects() -> tuple[str, ...]:
    return tuple(OBJECTS)


__all__ = ["Scene", "build_scene", "TABLE_Z", "FINGER_JOINTS", "EYE_CAMERA", "OVERVIEW_CAMERA"]
