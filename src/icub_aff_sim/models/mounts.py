"""Where the mk3 hand, its sites and the eye camera sit on icub-models' iCubGazeboV2_5:
the palm's pose in ``l_hand``, iKin's end-effector and the tool mount on the palm, and
the left eye in the head.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import mujoco
import numpy as np

from . import assets, eye
from .postures import NECK_JOINTS
from .urdf import fmt, urdf_joint_origin

#: Pose of the mk3 palm frame in V2_5's ``l_hand`` frame. Found by fitting the mk3 palm
#: and straight fingers to V2_5's fused hand mesh (fingers along +x of both frames,
#: thumb along mk3 -y = l_hand +z, hand tilted 18 deg about y; mean fit error 4 mm) and
#: checked by rendering (assets/icub_mjcf/README.md).
HAND_POS = (0.08606, -0.00109, 0.02214)

#: The hand's end-effector frame: the iKin arm chain's end, which the robot's Cartesian
#: controller moves (icub-models gives it as the fixed frame ``l_hand_dh_frame`` of
#: ``l_hand``). In the mk3 palm frame it lies 4.0 cm behind the base of the fingers, in the
#: palm, 1.5 mm off the palm surface, its axes within 3 deg of the palm frame's
#: (:func:`dh_frame_in_palm`). A site at the base of the fingers would hold every hand plan
#: 4 cm closer to the robot than the robot holds it, and a curled hand's fingers would pass
#: behind the object's centre (docs/calibration/hands-effector.md).
DH_FRAME_JOINT = "l_hand_dh_frame_fixed_joint"


def hand_quat() -> np.ndarray:
    """Rotation of the mk3 palm frame in l_hand: R_y(-18 deg) @ R_x(-90 deg)."""
    rx = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], dtype=float)  # R_x(-90 deg)
    a = math.radians(-18.0)
    ry = np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, (ry @ rx).reshape(-1))
    return quat


def eye_in_head(robot: mujoco.MjSpec) -> tuple[np.ndarray, np.ndarray]:
    """Pose (pos, quat) of the left eye camera in V2_5's ``head`` frame.

    The eye's pose in the root frame is iKin's left eye chain at the logged head joints
    (:func:`icub_aff_sim.models.eye.left_eye_pose`); the head's is V2_5's at the same
    joints. MuJoCo cameras look along their -z with +y up in the image, the iKin eye frame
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


def dh_frame_in_palm() -> tuple[np.ndarray, np.ndarray]:
    """Pose (pos, quat) of iKin's hand end-effector (``l_hand_dh_frame`` of V2_5's
    ``l_hand``) in the mk3 palm frame, through the palm's pose in ``l_hand``."""
    xyz, rot = urdf_joint_origin(assets.ICUB_ROBOT, DH_FRAME_JOINT)
    palm_rot = np.zeros(9)
    mujoco.mju_quat2Mat(palm_rot, hand_quat())
    palm_rot = palm_rot.reshape(3, 3)
    pos = palm_rot.T @ (xyz - np.asarray(HAND_POS))
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, (palm_rot.T @ rot).reshape(-1))
    return pos, quat


def palm_sites(palm_el: ET.Element) -> None:
    """Sites on the palm: ``palm`` (the hand's end-effector frame) and ``tool_mount``.

    mk3 palm frame: fingers along +x, thumb toward -y, palm surface facing -z, fingers
    curling toward -z. The ``palm`` site is iKin's end-effector frame (in the palm, 4 cm
    behind the base of the fingers, :func:`dh_frame_in_palm`), whose axes are the palm
    frame's to 3 deg: x toward the fingertips, y from thumb to little finger, z out of
    the back of the hand. With the hand orientation of docs/reference.md section 3 (columns x=(-1,0,0),
    y=(0,0,-1), z=(0,-1,0) in the root frame) the fingers point forward, the thumb up and
    the palm faces inward (+y), so the hand is thin across y where the taps approach the
    object at 5 cm, and curled fingers reach behind the object when drawing.
    """
    pos, quat = dh_frame_in_palm()
    ET.SubElement(palm_el, "site", name="palm", pos=fmt(pos), quat=fmt(quat))
    # Tools: handle across the palm (along mk3 y), shaft out of the thumb side (-y),
    # held in the closed fingers about 2 cm below the palm surface. The mount's axes:
    # x along the fingers, y out of the palm (mk3 -z), z toward the little finger (mk3 y).
    rot = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], dtype=float)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.reshape(-1))
    ET.SubElement(palm_el, "site", name="tool_mount", pos="-0.005 0 -0.022", quat=fmt(quat))
