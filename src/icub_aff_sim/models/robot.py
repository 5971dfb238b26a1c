"""Generate the committed MJCF assets from their sources.

``python -m icub_aff_sim.models.robot`` writes

- ``assets/icub_mjcf/icub_left_arm.xml``: root, torso (3 joints), chest, head (3 neck
  joints) and left arm (7 joints) of icub-models' ``iCubGazeboV2_5`` (kinematics, joint
  limits, inertias as published), with the ``left_hand_mk3`` hand (11 finger joints)
  attached at ``l_hand`` in place of the rigid fused hand;
- ``assets/tools/{stick,rake,hook}.xml`` and ``assets/objects/*.xml`` from the
  dimensions in :mod:`icub_aff_sim.models.props`.

``--check`` compares instead of writing and exits 1 when a committed file differs, so a
hand-edited asset or a changed icub-models release is caught (``tests/models/test_model.py``).

The URDF bodies are written by :mod:`.urdf`; the hand's, its sites' and the eye's poses
on V2_5 come from :mod:`.mounts`.
"""

from __future__ import annotations

import argparse
import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from ..config import PhysicsConfig
from . import assets, eye, props
from .mounts import HAND_POS, eye_in_head, hand_quat, palm_sites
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
from .urdf import BodyWriter, fmt, urdf_spec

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

#: Joint groups: (default class, joints).
JOINT_CLASSES: dict[str, tuple[str, ...]] = {
    "torso": TORSO_JOINTS,
    "neck": NECK_JOINTS,
    "arm": ARM_JOINTS,
    "finger": FINGER_JOINTS,
}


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
    robot = urdf_spec(assets.ICUB_ROBOT)
    hand = urdf_spec(assets.ICUB_HAND)

    root = ET.Element("mujoco", model="icub")
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    # the default step; a scene sets its config's after attaching this file (sim/scene.py)
    ET.SubElement(root, "option", timestep=f"{PhysicsConfig.timestep:g}",
                  integrator="implicitfast")
    _defaults(root)
    asset = ET.SubElement(root, "asset")
    ET.SubElement(asset, "material", name="icub_white", rgba="0.85 0.85 0.82 1")
    ET.SubElement(asset, "material", name="icub_dark", rgba="0.25 0.25 0.28 1")
    writer = BodyWriter(robot, asset, JOINT_CLASSES)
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
    # The head carries the robot's left eye camera (iKin's eye chain, models/eye.py).
    eye_pos, eye_quat = eye_in_head(robot)
    ET.SubElement(
        elements["head"], "camera", name="eye", pos=fmt(eye_pos), quat=fmt(eye_quat),
        fovy=fmt(eye.fovy_deg()),
    )

    # The mk3 hand, its own writer so its meshes join the same asset list.
    hwriter = BodyWriter(hand, asset, JOINT_CLASSES)
    hwriter.meshes = writer.meshes
    palm = hand.body("l_hand_palm_link")
    palm_el = hwriter.body(elements["l_hand"], palm, colliding=True, pos=HAND_POS, quat=hand_quat())
    palm_el.set("gravcomp", "1")

    def add_children(spec_body, el):
        for child in spec_body.bodies:
            cel = hwriter.body(el, child, colliding=True, fix_inertia=True)
            cel.set("gravcomp", "1")
            add_children(child, cel)

    add_children(palm, palm_el)
    palm_sites(palm_el)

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
            keys, "key", name=name, qpos=fmt([q[j] for j in qpos_order]),
            ctrl=fmt([q[j] for j in ctrl_order]),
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
