"""The iCub's left eye: its kinematics (iKin's eye chain) and its camera intrinsics.

The pose of the left eye camera in the root frame is the forward kinematics of the
iKin chain ``iCubEye("left_v2")`` (robotology/icub-main,
``src/libraries/iKin/src/iKinFwd.cpp``, ``iCubEye::allocate``): standard
Denavit-Hartenberg links for torso pitch, roll, yaw, neck pitch, roll, yaw, eyes tilt
and the left eye's pan (version + vergence / 2), after the fixed base transform H0.
The eye frame is the camera's: z along the optical axis, x to the image's right, y
down. ``v2`` matches the head of icub-models' iCubGazeboV2_5, the body we render
(its neck pitch sits 0.2233 m above the torso yaw axis, as in the v2 chain).

Intrinsics [px] at 320x240: the left camera of the example calibration file
``icubEyes.ini`` in the documentation of ``iKinGazeCtrl`` (icub-main,
``src/modules/iKinGazeCtrl/main.cpp``): fx 219.057, fy 219.028, cx 174.742, cy 102.874.
Pure numpy; knows nothing of MuJoCo.
"""

from __future__ import annotations

import math

import numpy as np

#: DH links (a [m], d [m], alpha [rad], offset [rad]) of iKin's ``iCubEye("left_v2")``.
LEFT_EYE_DH: tuple[tuple[float, float, float, float], ...] = (
    (0.032, 0.0, math.pi / 2, 0.0),  # torso pitch
    (0.0, -0.0055, math.pi / 2, -math.pi / 2),  # torso roll
    (0.0, -0.2233, -math.pi / 2, -math.pi / 2),  # torso yaw
    (0.0095, 0.0, math.pi / 2, math.pi / 2),  # neck pitch
    (0.0, 0.0, -math.pi / 2, -math.pi / 2),  # neck roll
    (-0.0509, 0.08205, -math.pi / 2, math.pi / 2),  # neck yaw
    (0.0, -0.034, -math.pi / 2, 0.0),  # eyes tilt (left eye: d = -0.034)
    (0.0, 0.0, math.pi / 2, -math.pi / 2),  # left eye pan = version + vergence / 2
)
#: iKin's base transform of the eye chain (root frame to the first link's frame).
EYE_H0 = np.array([[0, -1, 0, 0], [0, 0, -1, 0], [1, 0, 0, 0], [0, 0, 0, 1]], dtype=float)

#: Image size [px] of the iCub's cameras in the 2017 experiment.
EYE_IMAGE_SIZE = (320, 240)
#: Left camera intrinsics at 320x240 [px] (icubEyes.ini, see the module docstring).
EYE_FX, EYE_FY = 219.057, 219.028
EYE_CX, EYE_CY = 174.742, 102.874
#: The head joints logged with every hand view [deg]: neck pitch, roll, yaw.
LOGGED_NECK_DEG: tuple[float, float, float] = (-30.0, 0.0, 30.0)
#: Eyes tilt, version, vergence logged with every view [deg].
LOGGED_EYES_DEG: tuple[float, float, float] = (0.0, 0.0, 0.0)


def _dh(a: float, d: float, alpha: float, theta: float) -> np.ndarray:
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(
        [[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1]]
    )


def left_eye_pose(
    torso_deg=(0.0, 0.0, 0.0), neck_deg=LOGGED_NECK_DEG, eyes_deg=LOGGED_EYES_DEG
) -> np.ndarray:
    """The 4x4 pose of the left eye camera in the root frame [m].

    Args:
        torso_deg: torso pitch, roll, yaw [deg] (our joint order).
        neck_deg: neck pitch, roll, yaw [deg].
        eyes_deg: eyes tilt, version, vergence [deg].
    """
    tilt, version, vergence = eyes_deg
    q = np.radians([*torso_deg, *neck_deg, tilt, version + vergence / 2.0])
    h = EYE_H0.copy()
    for (a, d, alpha, offset), theta in zip(LEFT_EYE_DH, q, strict=True):
        h = h @ _dh(a, d, alpha, theta + offset)
    return h


def fovy_deg(height: int = EYE_IMAGE_SIZE[1]) -> float:
    """Vertical field of view [deg] of the left camera at ``height`` px (fy scales with it)."""
    fy = EYE_FY * height / EYE_IMAGE_SIZE[1]
    return math.degrees(2.0 * math.atan(height / 2.0 / fy))


__all__ = ["left_eye_pose", "fovy_deg", "LEFT_EYE_DH", "EYE_FX", "EYE_FY", "EYE_CX", "EYE_CY"]
