"""Per-step trajectories of a trial: a trial observer (trial.Observer) that samples the scene.

One sample per control period (25 Hz of simulated time): the time, the action's phase,
the torso and arm joint angles, the effector's pose (the palm or the tool's working point,
as simulated), the object's pose and whether the hand or tool touches the object. Samples
are columns of plain lists, so they travel from a worker process as they are; the table
at rest is trajectory_table.TRAJECTORY_SCHEMA.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..models.postures import ARM_JOINTS, TORSO_JOINTS
from .scene import Scene

#: Joints sampled, in this order; columns ``q_<joint>`` [rad].
JOINTS: tuple[str, ...] = TORSO_JOINTS + ARM_JOINTS
POSE_COLUMNS: tuple[str, ...] = ("x", "y", "z", "qw", "qx", "qy", "qz")
EFFECTOR_COLUMNS: tuple[str, ...] = tuple(f"effector_{c}" for c in POSE_COLUMNS)
OBJECT_COLUMNS: tuple[str, ...] = tuple(f"object_{c}" for c in POSE_COLUMNS)
JOINT_COLUMNS: tuple[str, ...] = tuple(f"q_{j}" for j in JOINTS)
COLUMNS: tuple[str, ...] = ("trial_id", "step", "time", "phase", *JOINT_COLUMNS,
                            *EFFECTOR_COLUMNS, *OBJECT_COLUMNS, "contact")


class TrajectoryRecorder:
    """Samples one trial; ``columns()`` gives the samples as {column: list}."""

    def __init__(self, trial_id: str):
        self.trial_id = trial_id
        self._rows: list[tuple] = []
        self._scene_key = None

    def _prepare(self, scene: Scene) -> None:
        m = scene.model
        self._qadr = np.array([scene.joint_qpos_adr(j) for j in JOINTS])
        self._site = m.site(scene.effector_site).id
        self._oadr = scene.object_qpos_adr()
        self._toucher = set(scene.toucher_geoms())
        self._object = set(scene.object_geoms.tolist())
        self._scene_key = id(scene)

    def _contact(self, d: mujoco.MjData) -> bool:
        for i in range(d.ncon):
            c = d.contact[i]
            if (c.geom1 in self._object and c.geom2 in self._toucher) or (
                c.geom2 in self._object and c.geom1 in self._toucher
            ):
                return True
        return False

    def __call__(self, phase: str, scene: Scene) -> None:
        if self._scene_key != id(scene):
            self._prepare(scene)
        d = scene.data
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, d.site_xmat[self._site])
        self._rows.append((
            float(d.time), phase, d.qpos[self._qadr].tolist(),
            [*d.site_xpos[self._site].tolist(), *quat.tolist()],
            d.qpos[self._oadr : self._oadr + 7].tolist(), self._contact(d),
        ))

    def columns(self) -> dict[str, list]:
        out: dict[str, list] = {c: [] for c in COLUMNS}
        for step, (t, phase, q, eff, obj, contact) in enumerate(self._rows):
            out["trial_id"].append(self.trial_id)
            out["step"].append(step)
            out["time"].append(t)
            out["phase"].append(phase)
            for c, v in zip(JOINT_COLUMNS, q, strict=True):
                out[c].append(v)
            for c, v in zip(EFFECTOR_COLUMNS, eff, strict=True):
                out[c].append(v)
            for c, v in zip(OBJECT_COLUMNS, obj, strict=True):
                out[c].append(v)
            out["contact"].append(contact)
        return out
