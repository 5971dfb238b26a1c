"""The fixed orientations and motion profile the actions use: the hand's and a held
tool's effector orientation, rotations about one axis, the minimum-jerk profile.

Pure numpy (no MuJoCo): the tool family's geometry checks use them without a scene.
"""

from __future__ import annotations

import numpy as np

#: The hand orientation of the experiment (docs/reference.md section 3): columns x=(-1,0,0),
#: y=(0,0,-1), z=(0,-1,0) in the root frame; for the model's palm site: fingers forward,
#: thumb up, palm facing inward (+y).
HAND_ROTATION = np.column_stack([[-1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, -1.0, 0.0]])


def tool_rotation(yaw_deg: float = 60.0) -> np.ndarray:
    """Effector orientation for a held tool: the hand orientation turned ``yaw_deg`` about z.

    The shaft leaves the fist on the thumb side, so with the hand orientation unchanged it
    would not point forward. Turned 60 deg, the shaft points forward and inward, the
    rake's bar and the hook's tip stay horizontal, and every target of the tool region is
    reachable (45 and 90 deg leave parts of it out of reach).
    """
    a = np.radians(yaw_deg)
    rz = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    return rz @ HAND_ROTATION


def axis_rotation(axis: int, angle: float) -> np.ndarray:
    """A rotation by ``angle`` [rad] about coordinate axis ``axis`` (0: x, 1: y, 2: z) that
    turns the lower of the two other axes toward the higher (right-handed about x and z,
    left-handed about y)."""
    c, s_ = np.cos(angle), np.sin(angle)
    i, j = [k for k in range(3) if k != axis]
    r = np.eye(3)
    r[i, i], r[i, j], r[j, i], r[j, j] = c, -s_, s_, c
    return r


def min_jerk(s: float) -> float:
    """Minimum-jerk profile 10 s^3 - 15 s^4 + 6 s^5 for s in [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))
