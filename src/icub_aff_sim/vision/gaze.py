"""The gaze at a tool or object: the head joints that put a point on the left eye's optical axis.

The hands are seen with the head at the logged joints (``eye.LOGGED_NECK_DEG``,
docs/reference.md section 2); tools and objects with the head turned to look at them, as
the robot fixated what it segmented.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..models import eye

#: Neck limits for the gaze at tools and objects [deg] (pitch, yaw), within V2_5's.
_NECK_PITCH = (-40.0, 30.0)
_NECK_YAW = (-55.0, 55.0)
#: Eyes tilt range [deg] (iKin's eye chain).
_EYE_TILT = (-35.0, 15.0)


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


__all__ = ["Gaze", "gaze_at"]
