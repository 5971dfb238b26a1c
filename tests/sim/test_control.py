"""The controller's IK runs on the kinematic chain alone: the same poses and the same
solutions as mink on the whole scene, at a third of the cost."""

import mink
import mujoco
import numpy as np
import pytest

from icub_aff_sim.sim.control import (
    CONTROL_DT,
    CONTROLLED_JOINTS,
    MAX_JOINT_SPEED,
    CartesianController,
)
from icub_aff_sim.sim.frames import tool_rotation
from icub_aff_sim.sim.noise import Grasp, place_tool, tool_pose
from icub_aff_sim.sim.scene import ROBOT, build_scene


def scene_and_controller(man: str, **kw):
    scene = build_scene(man, "pear", **kw)
    scene.set_posture()
    mujoco.mj_forward(scene.model, scene.data)
    ctl = CartesianController(scene, rotation=tool_rotation() if scene.is_tool else None)
    return scene, ctl


def scene_site_pose(scene, q: dict) -> tuple[np.ndarray, np.ndarray]:
    d = mujoco.MjData(scene.model)
    d.qpos[:] = scene.data.qpos
    for j, v in q.items():
        d.qpos[scene.joint_qpos_adr(j)] = v
    mujoco.mj_kinematics(scene.model, d)
    site = d.site(scene.effector_site)
    return site.xpos.copy(), site.xmat.copy()


@pytest.mark.parametrize("man", ["straight", "hook"])
def test_the_chain_puts_the_effector_where_the_scene_does_bit_for_bit(man):
    scene, ctl = scene_and_controller(man)
    if man == "hook":
        # a grasp slid and turned moves the tool's body and its site in the scene's model
        place_tool(scene.model, tool_pose(scene), Grasp(slide=0.03, yaw=0.2, tilt=0.05, roll=0.1))
    ctl.reset()
    chain = ctl._chain.model
    cd = mujoco.MjData(chain)
    rng = np.random.default_rng(0)
    for _ in range(10):
        lo, hi = chain.jnt_range[:, 0], chain.jnt_range[:, 1]
        cd.qpos[:] = lo + (hi - lo) * rng.random(chain.nq)
        mujoco.mj_kinematics(chain, cd)
        q = {name[len(ROBOT):]: cd.qpos[chain.jnt_qposadr[chain.joint(name).id]]
             for name in ctl._chain.joints}
        pos, mat = scene_site_pose(scene, q)
        site = cd.site(scene.effector_site)
        np.testing.assert_array_equal(site.xpos, pos)
        np.testing.assert_array_equal(site.xmat, mat)


def test_the_chain_solves_the_problem_mink_solves_on_the_whole_scene():
    """100 control periods toward a moving target: the chain's reference and mink's on
    the scene's 30 degrees of freedom (20 of them frozen) part by less than 1e-9 rad."""
    scene, ctl = scene_and_controller("rake")
    m = scene.model
    full = mink.Configuration(m)
    q = scene.data.qpos.copy()
    for j in range(m.njnt):  # into the ranges, as the controller's reset puts its reference
        if m.jnt_limited[j] and m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
            a = m.jnt_qposadr[j]
            q[a] = np.clip(q[a], m.jnt_range[j, 0] + 1e-6, m.jnt_range[j, 1] - 1e-6)
    full.update(q)
    frame = mink.FrameTask(scene.effector_site, "site", position_cost=1.0, orientation_cost=0.5,
                           lm_damping=1e-3)
    posture = mink.PostureTask(m, cost=1e-2)
    posture.set_target(full.q)
    qadr = [scene.joint_qpos_adr(j) for j in CONTROLLED_JOINTS]
    dofs = {int(m.jnt_dofadr[m.joint(ROBOT + j).id]) for j in CONTROLLED_JOINTS}
    frozen = [mink.DofFreezingTask(m, dof_indices=[i for i in range(m.nv) if i not in dofs])]
    limits = [mink.ConfigurationLimit(m),
              mink.VelocityLimit(m, {ROBOT + j: MAX_JOINT_SPEED for j in CONTROLLED_JOINTS})]
    home = ctl.home_position
    for k in range(100):
        target = home + np.array([-0.05, 0.05, -0.05]) * min(1.0, k / 60)
        ctl._solve(target, ctl.rotation)
        frame.set_target(mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(ctl.rotation), target))
        v = mink.solve_ik(full, [frame, posture], CONTROL_DT, "daqp", damping=1e-4, limits=limits,
                          constraints=frozen)
        full.integrate_inplace(v, CONTROL_DT)
    ours = np.array(list(ctl.reference_angles().values()))
    assert np.abs(ours - full.q[qadr]).max() < 1e-9
    # and the reference has gone where it was sent
    assert np.linalg.norm(ctl.effector_pose()[0] - (home + np.array([-0.05, 0.05, -0.05]))) < 0.01


def test_a_compliant_grasps_joints_are_in_the_chain_and_held_by_the_physics():
    scene, ctl = scene_and_controller("stick", grasp_compliance=0.5)
    names = ctl._chain.joints
    assert [ROBOT + j for j in CONTROLLED_JOINTS] == [n for n in names if n[len(ROBOT):] in CONTROLLED_JOINTS]
    grasp = [n for n in names if n[len(ROBOT):] not in CONTROLLED_JOINTS]
    assert len(grasp) == 2 and all("grasp_" in n for n in grasp)
    # the grasp deflected in the physics: the chain takes its angles and the IK keeps them
    for n in grasp:
        scene.data.qpos[scene.model.jnt_qposadr[scene.model.joint(n).id]] = 0.05
    ctl.reset()
    for _ in range(20):
        ctl._solve(ctl.home_position + np.array([-0.05, 0.0, 0.0]), ctl.rotation)
    chain = ctl._chain.model
    for n in grasp:
        assert ctl.configuration.q[chain.jnt_qposadr[chain.joint(n).id]] == pytest.approx(0.05, abs=1e-12)


def test_the_joint_box_gives_mink_s_two_limits_solution_bit_for_bit():
    """The ranges and speeds as one box: the same steps as mink's ConfigurationLimit and
    VelocityLimit, through a move that drives the elbow into its range's end."""
    scene, ctl = scene_and_controller("straight")
    chain = ctl._chain.model
    mine = mink.Configuration(chain)
    mine.update(ctl.configuration.q.copy())
    limits = [mink.ConfigurationLimit(chain),
              mink.VelocityLimit(chain, {ROBOT + j: MAX_JOINT_SPEED for j in CONTROLLED_JOINTS})]
    at_limit = 0
    for k in range(80):
        target = ctl.home_position + np.array([-0.6, 0.0, 0.0]) * min(1.0, k / 20)  # out of reach
        ctl._solve(target, ctl.rotation)
        ctl.frame_task.set_target(
            mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(ctl.rotation), target))
        v = mink.solve_ik(mine, [ctl.frame_task, ctl.posture_task], CONTROL_DT, "daqp", damping=1e-4,
                          limits=limits)
        mine.integrate_inplace(v, CONTROL_DT)
        np.testing.assert_array_equal(ctl.configuration.q, mine.q)
        at_limit += int(np.any(np.isclose(mine.q, chain.jnt_range[:, 1], atol=1e-3)
                               | np.isclose(mine.q, chain.jnt_range[:, 0], atol=1e-3)))
    assert at_limit > 10  # the box was binding, not idle
