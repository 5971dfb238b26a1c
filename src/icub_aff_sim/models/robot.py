"""Generate the committed MJCF assets from their sources.

``python -m icub_aff_sim.models.robot`` writes

- ``assets/icub_mjcf/icub_left_arm.xml``: root, torso (3 joints), chest, head (3 neck
  joints) and left arm (7 joints) of icub-models' ``iCubGazeboV2_5`` (kinematics, joint
  limits, inertias as published), with the ``left_hand_mk3`` hand (11 finger joints)
  attached at ``l_hand`` in place of the rigid fused hand;
- ``assets/tools/{stick,rake,hook}.xml`` and ``assets/objects/*.xml`` from the
  dimensions in :mod:`icub_aff_sim.models.props`.

``--check`` compares instead of writing and exits 1 when a committed file differs, so a
hand-edited asset or a changed icub-models release is caught (``tests/test_model.py``).
"""

from __future__ import annotations

import argparse
import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

from . import assets, eye, props
from .postures import (
    ARM_HOME_DEG,
    ARM_JOINTS,
    FINGER_JOINTS,
    NECK_HOME_DEG,
    NECK_JOINTS,
    POSTURES,
    TOOL_GRASP,
    TORSO_JOINTS,
)

#: Links kept from iCubGazeboV2_5, parent before child.
ROBOT_LINKS: tuple[str, ...] = (
    "root_link",
    "torso_1",
    "torso_2",
    "chest",
    "neck_1",
    "neck_2",
    "head",
    "l_shoulder_1",
    "l_shoulder_2",
    "l_shoulder_3",
    "l_upper_arm",
    "l_elbow_1",
    "l_forearm",
    "l_wrist_1",
    "l_hand",
)
#: Links of the robot that get collision geoms: the parts that can touch table or object.
COLLIDING_LINKS = {"l_forearm", "l_wrist_1"}

#: Pose of the mk3 palm frame in V2_5's ``l_hand`` frame. Found by fitting the mk3 palm
#: and straight fingers to V2_5's fused hand mesh (fingers along +x of both frames,
#: thumb along mk3 -y = l_hand +z, hand tilted 18 deg about y; mean fit error 4 mm) and
#: checked by rendering (assets/icub_mjcf/README.md).
HAND_POS = (0.08606, -0.00109, 0.02214)

#: The hand's end-effector frame: the iKin arm chain's end, which the robot's Cartesian
#: controller moved (icub-models gives it as the fixed frame ``l_hand_dh_frame`` of
#: ``l_hand``). In the mk3 palm frame it lies 4.0 cm behind the base of the fingers, in the
#: palm, 1.5 mm off the palm surface, its axes within 3 deg of the palm frame's
#: (:func:`_dh_frame_in_palm`). Until issue 8 the site sat at the base of the fingers
#: (0.01, 0, -0.006): every hand plan then held the hand 4 cm closer to the robot than
#: the robot held it, so a curled hand's fingers passed behind the object's centre (taps
#: moved it away from the robot, pushes fell 5 cm short; assets/icub_mjcf/README.md).
DH_FRAME_JOINT = "l_hand_dh_frame_fixed_joint"

#: Joint groups: (default class, joints).
JOINT_CLASSES: dict[str, tuple[str, ...]] = {
    "torso": TORSO_JOINTS,
    "neck": NECK_JOINTS,
    "arm": ARM_JOINTS,
    "finger": FINGER_JOINTS,
}


def _fmt(values, digits: int = 6) -> str:
    """Numbers at ``digits`` significant digits; rounding residue (|v| < 1e-12, e.g. the
    zero components of a quaternion, whose last bits follow the CPU's libm) as 0, so the
    generated files are the same on every machine."""
    out = []
    for v in np.atleast_1d(np.asarray(values, dtype=float)):
        s = f"{0.0 if abs(v) < 1e-12 else v:.{digits}g}"
        if s in ("-0", "-0.0"):
            s = "0"
        out.append(s)
    return " ".join(out)


def _hand_quat() -> np.ndarray:
    """Rotation of the mk3 palm frame in l_hand: R_y(-18 deg) @ R_x(-90 deg)."""
    rx = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], dtype=float)  # R_x(-90 deg)
    a = math.radians(-18.0)
    ry = np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, (ry @ rx).reshape(-1))
    return quat


def _eye_in_head(robot: mujoco.MjSpec) -> tuple[np.ndarray, np.ndarray]:
    """Pose (pos, quat) of the left eye camera in V2_5's ``head`` frame.

    The eye's pose in the root frame is iKin's left eye chain at the logged head joints
    (:func:`icub_aff_sim.eye.left_eye_pose`); the head's is V2_5's at the same joints.
    MuJoCo cameras look along their -z with +y up in the image, the iKin eye frame
    along +z with +y down: a half turn about x between the two.
    """
    model = robot.compile()
    data = mujoco.MjData(model)
    for name, value in zip(NECK_JOINTS, eye.LOGGED_NECK_DEG, strict=True):
        data.qpos[model.jnt_qposadr[model.joint(name).id]] = math.radians(value)
    mujoco.mj_kinematics(model, data)
    head_pos = data.body("head").xpos
    head_rot = data.body("head").xmat.reshape(3, 3)
    pose = eye.left_eye_pose(neck_deg=eye.LOGGED_NECK_DEG)
    cam_rot = pose[:3, :3] @ np.diag([1.0, -1.0, -1.0])
    pos = head_rot.T @ (pose[:3, 3] - head_pos)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, (head_rot.T @ cam_rot).reshape(-1))
    return pos, quat


def _mk3_link_inertia(spec_body, mesh_dir: Path) -> np.ndarray | None:
    """Inertia of an mk3 link from its mesh, when the URDF's is a placeholder.

    The left_hand_mk3 URDF gives 0.01 kg m^2 for links of about 10 g (placeholders,
    ~1000x too large, which would make the fingers sluggish). We scale the inertia of
    the link's solid mesh to the URDF mass instead (trimesh, uniform density).
    Returns fullinertia (ixx iyy izz ixy ixz iyz) about the URDF centre of mass, or None.
    """
    import trimesh

    full = np.asarray(spec_body.fullinertia)
    if not np.isclose(full[0], 0.01):
        return None
    geoms = [g for g in spec_body.geoms if g.meshname]
    if not geoms:
        return None
    g = geoms[0]
    mesh = trimesh.load(mesh_dir / f"{g.meshname}.stl", force="mesh")
    mesh.apply_scale(0.001)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, np.asarray(g.quat, dtype=float))
    tf = np.eye(4)
    tf[:3, :3] = rot.reshape(3, 3)
    tf[:3, 3] = g.pos
    mesh.apply_transform(tf)
    mass = float(spec_body.mass)
    inertia = mesh.moment_inertia * (mass / mesh.mass)  # about the mesh centre of mass
    # shift to the URDF centre of mass (parallel axis theorem)
    d = np.asarray(spec_body.ipos) - mesh.center_mass
    inertia = inertia + mass * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
    return np.array(
        [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]
    )


class _Writer:
    """Walks MjSpec bodies of a URDF import and writes Menagerie-style MJCF elements."""

    def __init__(self, spec: mujoco.MjSpec, mesh_dir: Path, asset_el: ET.Element):
        self.spec = spec
        self.mesh_dir = mesh_dir
        self.asset_el = asset_el
        self.meshes: set[str] = set()

    def mesh(self, name: str) -> None:
        if name in self.meshes:
            return
        m = self.spec.mesh(name)
        ET.SubElement(
            self.asset_el, "mesh", name=name, file=Path(m.file).name, scale=_fmt(m.scale)
        )
        self.meshes.add(name)

    def body(
        self, parent_el: ET.Element, b, colliding: bool, fix_inertia: bool = False, pos=None, quat=None
    ) -> ET.Element:
        el = ET.SubElement(parent_el, "body", name=b.name)
        p = b.pos if pos is None else pos
        q = b.quat if quat is None else quat
        if np.any(np.abs(p) > 0):
            el.set("pos", _fmt(p))
        if not np.allclose(q, [1, 0, 0, 0]):
            el.set("quat", _fmt(q))
        full = _mk3_link_inertia(b, self.mesh_dir) if fix_inertia else None
        if full is None:
            full = np.asarray(b.fullinertia)
        ET.SubElement(el, "inertial", pos=_fmt(b.ipos), mass=_fmt(b.mass), fullinertia=_fmt(full))
        for j in b.joints:
            jel = ET.SubElement(el, "joint", name=j.name, **{"class": self.joint_class(j.name)})
            if np.any(np.abs(j.pos) > 0):
                jel.set("pos", _fmt(j.pos))
            jel.set("axis", _fmt(np.asarray(j.axis) / np.linalg.norm(j.axis)))
            jel.set("range", _fmt(j.range))
        for g in b.geoms:
            if not g.meshname:
                continue
            self.mesh(g.meshname)
            attrs = {"mesh": g.meshname}
            if np.any(np.abs(g.pos) > 0):
                attrs["pos"] = _fmt(g.pos)
            if not np.allclose(g.quat, [1, 0, 0, 0]):
                attrs["quat"] = _fmt(g.quat)
            ET.SubElement(el, "geom", **{"class": "visual"}, **attrs)
            if colliding:
                ET.SubElement(el, "geom", **{"class": "collision"}, **attrs)
        return el

    @staticmethod
    def joint_class(name: str) -> str:
        for cls, names in JOINT_CLASSES.items():
            if name in names:
                return cls
        raise ValueError(f"joint {name} has no class")


def _urdf_spec(robot: str) -> mujoco.MjSpec:
    return mujoco.MjSpec.from_string(assets.icub_urdf_for_mujoco(robot, discard_visual=True))


def _defaults(root: ET.Element) -> None:
    default = ET.SubElement(root, "default")
    icub = ET.SubElement(default, "default", {"class": "icub"})
    ET.SubElement(icub, "geom", type="mesh")
    ET.SubElement(icub, "site", group="5", rgba="1 0 0 1", size="0.005")
    vis = ET.SubElement(icub, "default", {"class": "visual"})
    ET.SubElement(
        vis, "geom", contype="0", conaffinity="0", group="2", material="icub_white", density="0"
    )
    col = ET.SubElement(icub, "default", {"class": "collision"})
    # contype 2 / conaffinity 1: robot geoms never collide with each other (2 & 1 = 0)
    # but do with the world's geoms (contype 1, conaffinity 3).
    ET.SubElement(
        col, "geom", contype="2", conaffinity="1", group="3", condim="4", friction="0.8 0.01 0.001",
        solref="0.004 1", density="0",
    )
    for cls, damping, armature, kp, force in (
        ("torso", "5", "0.05", "800", "80"),
        ("neck", "1", "0.01", "50", "10"),
        ("arm", "1.5", "0.02", "150", "40"),
        ("finger", "0.02", "0.0005", "0.08", "0.2"),
    ):
        d = ET.SubElement(icub, "default", {"class": cls})
        ET.SubElement(d, "joint", damping=damping, armature=armature)
        ET.SubElement(d, "position", kp=kp, forcerange=f"-{force} {force}", inheritrange="1")


def build_icub_xml() -> str:
    """The MJCF text of the iCub torso, head and left arm with the mk3 hand."""
    mesh_dir = assets.icub_mesh_dir()
    robot = _urdf_spec(assets.ICUB_ROBOT)
    hand = _urdf_spec(assets.ICUB_HAND)

    root = ET.Element("mujoco", model="icub")
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    ET.SubElement(root, "option", timestep="0.002", integrator="implicit")
    _defaults(root)
    asset = ET.SubElement(root, "asset")
    ET.SubElement(asset, "material", name="icub_white", rgba="0.85 0.85 0.82 1")
    ET.SubElement(asset, "material", name="icub_dark", rgba="0.25 0.25 0.28 1")
    writer = _Writer(robot, mesh_dir, asset)
    world = ET.SubElement(root, "worldbody")

    elements: dict[str, ET.Element] = {}
    for name in ROBOT_LINKS:
        b = robot.body(name)
        parent = b.parent.name
        parent_el = elements.get(parent)
        if parent_el is None:
            parent_el = ET.SubElement(world, "body", name="icub", childclass="icub")
            ET.SubElement(
                parent_el,
                "site",
                name="root_frame",
                size="0.01",
                **{"group": "5"},
            )
        el = writer.body(parent_el, b, colliding=name in COLLIDING_LINKS)
        if name == "l_hand":
            # the fused V2_5 hand is replaced by the mk3 hand below
            for g in list(el.findall("geom")):
                el.remove(g)
        # gravity compensation stands in for the robot's torque-level controllers, so
        # the position actuators only track (the real iCub holds its posture)
        el.set("gravcomp", "1")
        elements[name] = el
    # The head carries the robot's left eye camera (iKin's eye chain, icub_aff_sim.eye).
    eye_pos, eye_quat = _eye_in_head(robot)
    ET.SubElement(
        elements["head"], "camera", name="eye", pos=_fmt(eye_pos), quat=_fmt(eye_quat),
        fovy=_fmt(eye.fovy_deg()),
    )

    # The mk3 hand, its own writer so its meshes join the same asset list.
    hwriter = _Writer(hand, mesh_dir, asset)
    hwriter.meshes = writer.meshes
    palm = hand.body("l_hand_palm_link")
    palm_el = hwriter.body(elements["l_hand"], palm, colliding=True, pos=HAND_POS, quat=_hand_quat())
    palm_el.set("gravcomp", "1")

    def add_children(spec_body, el):
        for child in spec_body.bodies:
            cel = hwriter.body(el, child, colliding=True, fix_inertia=True)
            cel.set("gravcomp", "1")
            add_children(child, cel)

    add_children(palm, palm_el)
    _palm_sites(palm_el)

    _actuators(root)
    _keyframes(root, _joint_order(root))
    ET.indent(root, space="  ")
    header = (
        "<!-- Generated by `python -m icub_aff_sim.models.robot` from icub-models "
        f"({assets.ICUB_ROBOT} + {assets.ICUB_HAND}). Do not edit by hand.\n"
        "     Meshes are read at load time from the installed icub-models package.\n"
        "     Model data: CC BY-SA 4.0, see README.md. -->\n"
    )
    return header + ET.tostring(root, encoding="unicode") + "\n"


def _urdf_joint_origin(robot: str, joint: str) -> tuple[np.ndarray, np.ndarray]:
    """(xyz [m], rotation matrix) of a URDF joint's origin: the child's frame in the parent's."""
    el = ET.parse(assets.icub_urdf(robot)).getroot().find(f"joint[@name='{joint}']")
    if el is None:
        raise ValueError(f"{robot} has no joint {joint}")
    origin = el.find("origin")
    xyz = np.array([float(v) for v in origin.get("xyz", "0 0 0").split()])
    r, p, y = (float(v) for v in origin.get("rpy", "0 0 0").split())
    quat = np.zeros(4)
    mujoco.mju_euler2Quat(quat, np.array([r, p, y]), "XYZ")  # URDF: fixed-axis roll, pitch, yaw
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, quat)
    return xyz, mat.reshape(3, 3)


def _dh_frame_in_palm() -> tuple[np.ndarray, np.ndarray]:
    """Pose (pos, quat) of iKin's hand end-effector (``l_hand_dh_frame`` of V2_5's
    ``l_hand``) in the mk3 palm frame, through the palm's pose in ``l_hand``."""
    xyz, rot = _urdf_joint_origin(assets.ICUB_ROBOT, DH_FRAME_JOINT)
    palm_rot = np.zeros(9)
    mujoco.mju_quat2Mat(palm_rot, _hand_quat())
    palm_rot = palm_rot.reshape(3, 3)
    pos = palm_rot.T @ (xyz - np.asarray(HAND_POS))
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, (palm_rot.T @ rot).reshape(-1))
    return pos, quat


def _palm_sites(palm_el: ET.Element) -> None:
    """Sites on the palm: ``palm`` (the hand's end-effector frame) and ``tool_mount``.

    mk3 palm frame: fingers along +x, thumb toward -y, palm surface facing -z, fingers
    curling toward -z. The ``palm`` site is iKin's end-effector frame (in the palm, 4 cm
    behind the base of the fingers, :func:`_dh_frame_in_palm`), whose axes are the palm
    frame's to 3 deg: x toward the fingertips, y from thumb to little finger, z out of
    the back of the hand. With the hand orientation of docs/reference.md section 3 (columns x=(-1,0,0),
    y=(0,0,-1), z=(0,-1,0) in the root frame) the fingers point forward, the thumb up and
    the palm faces inward (+y), so the hand is thin across y where the taps approach the
    object at 5 cm, and curled fingers reach behind the object when drawing.
    """
    pos, quat = _dh_frame_in_palm()
    ET.SubElement(palm_el, "site", name="palm", pos=_fmt(pos), quat=_fmt(quat))
    # Tools: handle across the palm (along mk3 y), shaft out of the thumb side (-y),
    # held in the closed fingers about 2 cm below the palm surface. The mount's axes:
    # x along the fingers, y out of the palm (mk3 -z), z toward the little finger (mk3 y).
    rot = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], dtype=float)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.reshape(-1))
    ET.SubElement(palm_el, "site", name="tool_mount", pos="-0.005 0 -0.022", quat=_fmt(quat))


def _actuators(root: ET.Element) -> None:
    act = ET.SubElement(root, "actuator")
    for cls, names in JOINT_CLASSES.items():
        for j in names:
            ET.SubElement(act, "position", name=j, joint=j, **{"class": cls})


def _joint_order(root: ET.Element) -> list[str]:
    """Joint names in qpos order (depth-first tree order, as MuJoCo numbers them)."""
    return [j.get("name") for j in root.find("worldbody").iter("joint")]


def home_qpos(fingers: dict[str, float]) -> dict[str, float]:
    """Joint angles [rad] of the home posture with the given finger angles."""
    q = {j: 0.0 for j in TORSO_JOINTS}
    q.update({j: math.radians(v) for j, v in zip(NECK_JOINTS, NECK_HOME_DEG, strict=True)})
    q.update({j: math.radians(v) for j, v in zip(ARM_JOINTS, ARM_HOME_DEG, strict=True)})
    q.update(fingers)
    return q


def _keyframes(root: ET.Element, qpos_order: list[str]) -> None:
    ctrl_order = [a.get("joint") for a in root.find("actuator")]
    keys = ET.SubElement(root, "keyframe")
    postures = {"home": POSTURES["straight"]} | POSTURES | {"grasp": TOOL_GRASP}
    for name, posture in postures.items():
        q = home_qpos(posture.finger_targets())
        ET.SubElement(
            keys, "key", name=name, qpos=_fmt([q[j] for j in qpos_order]),
            ctrl=_fmt([q[j] for j in ctrl_order]),
        )


def generated_files() -> dict[Path, str]:
    """Every generated asset: path -> text."""
    base = assets.assets_dir()
    files = {base / "icub_mjcf" / "icub_left_arm.xml": build_icub_xml()}
    for name, text in props.tool_xmls().items():
        files[base / "tools" / f"{name}.xml"] = text
    for name, text in props.object_xmls().items():
        files[base / "objects" / f"{name}.xml"] = text
    return files


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m icub_aff_sim.models.robot",
        description="Regenerate the MJCF assets (iCub arm + mk3 hand, tools, objects).",
    )
    parser.add_argument(
        "--check", action="store_true", help="compare with the committed files, write nothing"
    )
    args = parser.parse_args(argv)
    stale = []
    for path, text in generated_files().items():
        old = path.read_text() if path.exists() else None
        if old == text:
            continue
        stale.append(path)
        if not args.check:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
            print(f"wrote {path}")
    if args.check and stale:
        print(
            "stale generated assets: " + ", ".join(str(p) for p in stale)
            + "; run `python -m icub_aff_sim.models.robot`",
            file=sys.stderr,
        )
        return 1
    if not stale:
        print("all generated assets are up to date")
    return 0


if __name__ == "__main__":
    sys.exit(main())
