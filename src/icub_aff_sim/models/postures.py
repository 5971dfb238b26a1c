"""Hand postures: the robot's joint values and how they map onto the mk3 hand's finger joints.

The 2017 experiment logged the 9 hand joints j7..j15 of the classic iCub hand
(docs/reference.md section 2). Our hand is the ``left_hand_mk3`` of icub-models, with 11 finger
joints and one pinky for ring and little. The mapping, joint by joint:

=====================  ==========================================  ====================
classic iCub joint     mk3 joint(s)                                 rule
=====================  ==========================================  ====================
j7  finger adduction   l_hand_index_adduction_joint                 j7, clipped to 0..10
j8  thumb opposition   l_hand_metacarpus_joint                      j8
(none)                 l_hand_thumb_rotation_joint                  THUMB_ROTATION_DEG
j9  thumb proximal     l_hand_thumb_proximal_joint                  j9
j10 thumb distal       l_hand_thumb_distal_joint                    j10
j11 index proximal     l_hand_index_proximal_joint                  j11
j12 index distal       l_hand_index_distal_joint                    j12
j13 middle proximal    l_hand_medium_proximal_joint                 j13
j14 middle distal      l_hand_medium_distal_joint                   j14
j15 ring+little        l_hand_pinky_proximal_joint, _distal_joint   2/3 j15, 1/3 j15
=====================  ==========================================  ====================

j15 drives the three phalanges of ring and little through one tendon; the mk3 pinky
has two flexing joints, so the proximal one takes two thirds of the angle and the
distal one the rest (arched 123 deg gives 82/41, next to the middle finger's 81/38).
Values are clipped to the mk3 joint limits. Knows nothing of tools or objects.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..core.names import lookup

#: The 11 finger joints of the mk3 hand, in the order of the model.
FINGER_JOINTS: tuple[str, ...] = (
    "l_hand_metacarpus_joint",
    "l_hand_thumb_rotation_joint",
    "l_hand_thumb_proximal_joint",
    "l_hand_thumb_distal_joint",
    "l_hand_index_adduction_joint",
    "l_hand_index_proximal_joint",
    "l_hand_index_distal_joint",
    "l_hand_medium_proximal_joint",
    "l_hand_medium_distal_joint",
    "l_hand_pinky_proximal_joint",
    "l_hand_pinky_distal_joint",
)

#: mk3 joint limits [deg] (from the left_hand_mk3 URDF).
FINGER_LIMITS_DEG: dict[str, tuple[float, float]] = {
    "l_hand_metacarpus_joint": (0.0, 80.0),
    "l_hand_thumb_rotation_joint": (-70.0, 0.0),
    "l_hand_thumb_proximal_joint": (0.0, 85.0),
    "l_hand_thumb_distal_joint": (0.0, 55.0),
    "l_hand_index_adduction_joint": (0.0, 10.0),
    "l_hand_index_proximal_joint": (0.0, 95.0),
    "l_hand_index_distal_joint": (0.0, 105.3),
    "l_hand_medium_proximal_joint": (0.0, 95.0),
    "l_hand_medium_distal_joint": (0.0, 105.3),
    "l_hand_pinky_proximal_joint": (0.0, 95.0),
    "l_hand_pinky_distal_joint": (0.0, 105.3),
}

#: The mk3 thumb has a rotation the classic hand lacks; 0 keeps the thumb in the
#: plane of the palm, along the index finger (at -30..-70 the thumb sticks out of the
#: silhouette and the straight hand loses its convexity; docs/calibration/hands.md) [deg].
THUMB_ROTATION_DEG = 0.0

#: Acting-arm joints of the left arm, in the order of the model.
ARM_JOINTS: tuple[str, ...] = (
    "l_shoulder_pitch",
    "l_shoulder_roll",
    "l_shoulder_yaw",
    "l_elbow",
    "l_wrist_prosup",
    "l_wrist_pitch",
    "l_wrist_yaw",
)
TORSO_JOINTS: tuple[str, ...] = ("torso_pitch", "torso_roll", "torso_yaw")
NECK_JOINTS: tuple[str, ...] = ("neck_pitch", "neck_roll", "neck_yaw")

#: Home posture of the acting arm (docs/reference.md section 3) [deg].
ARM_HOME_DEG: tuple[float, ...] = (-50.0, 60.0, 0.0, 40.0, 0.0, 0.0, 0.0)
#: Head during the hand imagination: neck pitch -30, looking down at the hand [deg].
NECK_HOME_DEG: tuple[float, ...] = (-30.0, 0.0, 0.0)


@dataclass(frozen=True)
class HandPosture:
    """One posture as logged on the robot: the classic joints j7..j15 [deg]."""

    name: str
    j7: float
    j8: float
    j9: float
    j10: float
    j11: float
    j12: float
    j13: float
    j14: float
    j15: float

    def finger_targets_deg(self) -> dict[str, float]:
        """The mk3 finger joint angles of this posture [deg], clipped to the joint limits."""
        raw = {
            "l_hand_metacarpus_joint": self.j8,
            "l_hand_thumb_rotation_joint": THUMB_ROTATION_DEG,
            "l_hand_thumb_proximal_joint": self.j9,
            "l_hand_thumb_distal_joint": self.j10,
            "l_hand_index_adduction_joint": self.j7,
            "l_hand_index_proximal_joint": self.j11,
            "l_hand_index_distal_joint": self.j12,
            "l_hand_medium_proximal_joint": self.j13,
            "l_hand_medium_distal_joint": self.j14,
            "l_hand_pinky_proximal_joint": self.j15 * 2.0 / 3.0,
            "l_hand_pinky_distal_joint": self.j15 / 3.0,
        }
        return {
            name: min(max(value, FINGER_LIMITS_DEG[name][0]), FINGER_LIMITS_DEG[name][1])
            for name, value in raw.items()
        }

    def finger_targets(self) -> dict[str, float]:
        """The mk3 finger joint angles of this posture [rad]."""
        return {k: math.radians(v) for k, v in self.finger_targets_deg().items()}


#: The three postures, with the values measured on the robot (docs/reference.md section 2).
POSTURES: dict[str, HandPosture] = {
    "straight": HandPosture("straight", 0, 10, 55, 33, 10, 10, 10, 10, 5),
    "arched": HandPosture("arched", 0, 11, 55, 34, 76, 71, 81, 38, 123),
    "bent": HandPosture("bent", 0, 10, 55, 34, 78, 10, 82, 33, 125),
}

#: The grasp that holds a tool's handle: every finger closed around it.
TOOL_GRASP = HandPosture("grasp", 0, 60, 60, 40, 85, 60, 85, 60, 180)


def hand_posture(name: str) -> HandPosture:
    """The posture of that name (``straight``, ``arched``, ``bent``; ``grasp`` for tools)."""
    if name == "grasp":
        return TOOL_GRASP
    return lookup(POSTURES, "hand posture", name)
