"""icub-models' URDFs as MJCF: a URDF read through MuJoCo's MjSpec and its bodies
written as Menagerie-style MJCF elements, with numbers formatted alike on every machine.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

from . import assets


def fmt(values, digits: int = 6) -> str:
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


def urdf_spec(robot: str) -> mujoco.MjSpec:
    """The MjSpec of icub-models' ``robot`` (visual geoms discarded)."""
    return mujoco.MjSpec.from_string(assets.icub_urdf_for_mujoco(robot, discard_visual=True))


def urdf_joint_origin(robot: str, joint: str) -> tuple[np.ndarray, np.ndarray]:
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


def mk3_link_inertia(spec_body) -> np.ndarray | None:
    """Inertia of an mk3 link from its mesh, when the URDF's is a placeholder.

    The left_hand_mk3 URDF gives 0.01 kg m^2 for links of about 10 g (placeholders,
    ~1000x too large, which would make the fingers sluggish). The inertia of the link's
    solid mesh, scaled to the URDF mass, stands in for it (trimesh, uniform density).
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
    mesh = trimesh.load(assets.icub_mesh(g.meshname), force="mesh")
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


class BodyWriter:
    """Walks MjSpec bodies of a URDF import and writes Menagerie-style MJCF elements;
    ``joint_classes``: default class -> its joints."""

    def __init__(self, spec: mujoco.MjSpec, asset_el: ET.Element,
                 joint_classes: dict[str, tuple[str, ...]]):
        self.spec = spec
        self.asset_el = asset_el
        self.joint_classes = joint_classes
        self.meshes: set[str] = set()

    def mesh(self, name: str) -> None:
        if name in self.meshes:
            return
        m = self.spec.mesh(name)
        ET.SubElement(
            self.asset_el, "mesh", name=name, file=Path(m.file).name, scale=fmt(m.scale)
        )
        self.meshes.add(name)

    def body(
        self, parent_el: ET.Element, b, colliding: bool, fix_inertia: bool = False, pos=None, quat=None
    ) -> ET.Element:
        el = ET.SubElement(parent_el, "body", name=b.name)
        p = b.pos if pos is None else pos
        q = b.quat if quat is None else quat
        if np.any(np.abs(p) > 0):
            el.set("pos", fmt(p))
        if not np.allclose(q, [1, 0, 0, 0]):
            el.set("quat", fmt(q))
        full = mk3_link_inertia(b) if fix_inertia else None
        if full is None:
            full = np.asarray(b.fullinertia)
        ET.SubElement(el, "inertial", pos=fmt(b.ipos), mass=fmt(b.mass), fullinertia=fmt(full))
        for j in b.joints:
            jel = ET.SubElement(el, "joint", name=j.name, **{"class": self.joint_class(j.name)})
            if np.any(np.abs(j.pos) > 0):
                jel.set("pos", fmt(j.pos))
            jel.set("axis", fmt(np.asarray(j.axis) / np.linalg.norm(j.axis)))
            jel.set("range", fmt(j.range))
        for g in b.geoms:
            if not g.meshname:
                continue
            self.mesh(g.meshname)
            attrs = {"mesh": g.meshname}
            if np.any(np.abs(g.pos) > 0):
                attrs["pos"] = fmt(g.pos)
            if not np.allclose(g.quat, [1, 0, 0, 0]):
                attrs["quat"] = fmt(g.quat)
            ET.SubElement(el, "geom", **{"class": "visual"}, **attrs)
            if colliding:
                ET.SubElement(el, "geom", **{"class": "collision"}, **attrs)
        return el

    def joint_class(self, name: str) -> str:
        for cls, names in self.joint_classes.items():
            if name in names:
                return cls
        raise ValueError(f"joint {name} has no class")
