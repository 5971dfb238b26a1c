"""IK cost: one control period's solve as the controller makes it (mink's tasks on the
kinematic chain alone, the joints' ranges and speeds as one box) and as mink makes it on the
whole scene (mink.solve_ik, its ConfigurationLimit and VelocityLimit over all 30 degrees
of freedom, 20 of them frozen), side by side.

Run: ``python benchmarks/ik_cost.py [--solves 130] [--repeats 5]``. For a hand's scene and
each tool's, each formulation solves ``--solves`` control periods toward a target moving
8.7 cm along a minimum-jerk line (about one trial's 25 Hz solves); the two alternate, so a
load that comes and goes weighs on both alike. The median of the repeats is printed per
solve, with the ratio controller / scene and the largest difference of the two references'
joint angles at the end (the same problem: a few 1e-14 rad). About 10 s.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import mink
import mujoco
import numpy as np

from icub_aff_sim.sim.control import (
    CONTROL_DT,
    CONTROLLED_JOINTS,
    MAX_JOINT_SPEED,
    CartesianController,
)
from icub_aff_sim.sim.frames import HAND_ROTATION, min_jerk, tool_rotation
from icub_aff_sim.sim.scene import ROBOT, build_scene


class WholeScene:
    """mink on the scene's own model: the controller's tasks and limits, every DoF but
    the torso's and the arm's frozen."""

    def __init__(self, scene, q0: np.ndarray):
        m = scene.model
        self.configuration = mink.Configuration(m)
        self.configuration.update(q0)
        self.frame = mink.FrameTask(scene.effector_site, "site", position_cost=1.0,
                                    orientation_cost=0.5, lm_damping=1e-3)
        self.posture = mink.PostureTask(m, cost=1e-2)
        self.posture.set_target(q0)
        dofs = {int(m.jnt_dofadr[m.joint(ROBOT + j).id]) for j in CONTROLLED_JOINTS}
        self.frozen = [mink.DofFreezingTask(m, dof_indices=[i for i in range(m.nv) if i not in dofs])]
        self.limits = [mink.ConfigurationLimit(m),
                       mink.VelocityLimit(m, {ROBOT + j: MAX_JOINT_SPEED for j in CONTROLLED_JOINTS})]
        self.qadr = [scene.joint_qpos_adr(j) for j in CONTROLLED_JOINTS]

    def solve(self, target, rotation):
        self.frame.set_target(mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(rotation), target))
        v = mink.solve_ik(self.configuration, [self.frame, self.posture], CONTROL_DT, "daqp",
                          damping=1e-4, limits=self.limits, constraints=self.frozen)
        self.configuration.integrate_inplace(v, CONTROL_DT)


def clamped_qpos(m, qpos) -> np.ndarray:
    q = qpos.copy()
    for j in range(m.njnt):
        if m.jnt_limited[j] and m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
            a = m.jnt_qposadr[j]
            q[a] = np.clip(q[a], m.jnt_range[j, 0] + 1e-6, m.jnt_range[j, 1] - 1e-6)
    return q


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--solves", type=int, default=130, help="solves per repeat (default 130)")
    parser.add_argument("--repeats", type=int, default=5, help="alternating repeats (default 5)")
    args = parser.parse_args()
    if args.solves < 1 or args.repeats < 1:
        parser.error("--solves and --repeats must be at least 1")
    print(f"load average {os.getloadavg()[0]:.1f}; {args.solves} solves x {args.repeats} repeats")
    for man in ("straight", "stick", "rake", "hook"):
        scene = build_scene(man, "pear")
        scene.set_posture()
        mujoco.mj_forward(scene.model, scene.data)
        rot = tool_rotation() if scene.is_tool else HAND_ROTATION
        q0 = scene.data.qpos.copy()
        offset = np.array([-0.05, 0.05, -0.05])
        times = {"chain": [], "scene": []}
        for _ in range(args.repeats):
            for kind in ("chain", "scene"):
                scene.data.qpos[:] = q0
                if kind == "chain":
                    ik = CartesianController(scene, rotation=rot)
                    solve, home = ik._solve, ik.home_position
                else:
                    ik = WholeScene(scene, clamped_qpos(scene.model, q0))
                    solve = ik.solve
                targets = [home + offset * min_jerk(k / args.solves) for k in range(1, args.solves + 1)]
                t = time.perf_counter()
                for target in targets:
                    solve(target, rot)
                times[kind].append((time.perf_counter() - t) / args.solves)
                if kind == "chain":
                    ours = np.array(list(ik.reference_angles().values()))
                else:
                    theirs = ik.configuration.q[ik.qadr]
        chain, whole = statistics.median(times["chain"]), statistics.median(times["scene"])
        print(f"{man:9s} controller {1e6 * chain:6.1f} us  scene {1e6 * whole:6.1f} us  ratio {chain / whole:.2f}"
              f"  references part by {np.abs(ours - theirs).max():.1e} rad")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
