"""The Cartesian controller: mink differential IK toward an end-effector target, as joint targets.

Like the iCub's own Cartesian controller, it keeps a kinematic reference configuration
of torso (3 joints) and arm (7 joints), moves it toward the target with mink (a
FrameTask on the effector site, a PostureTask toward the home posture, the joints'
ranges and speeds), and hands those joint angles to the
position actuators while the physics steps, so contacts and object motion come from
the simulation, not from the kinematics.

The IK runs on the kinematic chain alone: a model of the bodies from the world to the
effector's, with their joints, poses and masses copied from the scene's compiled model
(:class:`ChainModel`). Its effector pose is the scene's bit for bit at the same joint
angles, and the QP has the chain's 10 joints instead of the scene's 30 degrees of freedom
with 20 frozen, its joint ranges and speeds one box (:class:`JointBox`): the same
solution to 1e-14 rad in about 0.55 of the time mink.solve_ik took on the whole scene
(benchmarks/ik_cost.py).

A target is *reachable* when the reference ends within ``POSITION_TOLERANCE`` [m] and
``ORIENTATION_TOLERANCE`` [rad] of it; :meth:`CartesianController.settle` reports the
final errors so callers can refuse an unreachable plan.
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import mujoco
import numpy as np
import qpsolvers
from mink.limits.limit import Constraint, Limit

from ..models.postures import ARM_JOINTS, TORSO_JOINTS
from .frames import HAND_ROTATION, min_jerk
from .scene import ROBOT, Scene

#: Joints the controller moves.
CONTROLLED_JOINTS: tuple[str, ...] = TORSO_JOINTS + ARM_JOINTS
#: Largest reference joint speed [rad/s] (the iCub arm moves well below this).
MAX_JOINT_SPEED = 2.0
#: What a long step undone restores (controller._step_physics): everything the next step
#: integrates from (MuJoCo's state for integration: time, positions, velocities, controls,
#: the solver's warm start).
_STATE = mujoco.mjtState.mjSTATE_INTEGRATION
#: Control period [s]: one IK solve per period (25 Hz); the joint targets are
#: interpolated linearly over the physics steps in between, so the servos see a smooth
#: reference (a real robot's controller interpolates likewise).
CONTROL_DT = 0.04
#: Integration step of :meth:`CartesianController.settle` [s]: larger, so the velocity
#: limit lets the reference converge in a few dozen solves.
SETTLE_DT = 0.1
#: settle stops early once the reference is within this share of both tolerances.
SETTLE_EARLY = 0.25
#: Posture task cost of the reachability check's second try (reach.reach: a waypoint
#: the controller's own posture cost misses is settled once more from the same start
#: with this one), a tenth of the controller's: the iCub's Cartesian solver (iKinSlv)
#: makes the position a constraint and its rest posture only a cost, so the posture
#: never costs it reach. Measured on the paper's trials: docs/calibration/hands-effector.md.
REACH_POSTURE_COST = 1e-3
#: A target is reached when the IK reference is this close [m], [rad].
POSITION_TOLERANCE = 0.01
ORIENTATION_TOLERANCE = 0.10


@dataclass
class TrackingError:
    position: float  # [m]
    orientation: float  # [rad]

    @property
    def reached(self) -> bool:
        return self.position <= POSITION_TOLERANCE and self.orientation <= ORIENTATION_TOLERANCE


class ChainModel:
    """The kinematic chain from the world to ``site``'s body, as a model of its own.

    Every body on the path keeps its pose in its parent, its joints (hinges and slides:
    position, axis, range) and its mass, so the chain's kinematics are the scene's: the
    site's pose at the same joint angles is the same, bit for bit (tests/sim/
    test_control.py). :meth:`from_scene` takes a scene configuration's angles of the
    chain's joints, after copying the bodies' and the site's poses again (a trial's
    grasp noise moves the held tool).
    """

    def __init__(self, model: mujoco.MjModel, site: str):
        self.scene_model = model
        s = model.site(site)
        self.site = int(s.id)
        path, b = [], int(s.bodyid[0])
        while b != 0:
            path.append(b)
            b = int(model.body_parentid[b])
        self.bodies = np.array(path[::-1], dtype=int)
        spec = mujoco.MjSpec()
        spec.compiler.degree = False
        parent = spec.worldbody
        joints = []
        for b in self.bodies:
            body = parent.add_body(name=model.body(b).name, pos=model.body_pos[b], quat=model.body_quat[b])
            if model.body_mass[b] > 0:
                body.mass = model.body_mass[b]
                body.ipos = model.body_ipos[b]
                body.iquat = model.body_iquat[b]
                body.inertia = model.body_inertia[b]
                body.explicitinertial = True
            for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
                kind = mujoco.mjtJoint(int(model.jnt_type[j]))
                if kind not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
                    raise ValueError(f"the chain to {site!r} has a {kind.name} joint, "
                                     f"{model.joint(j).name!r}: only hinges and slides are supported")
                body.add_joint(name=model.joint(j).name, type=kind, pos=model.jnt_pos[j],
                               axis=model.jnt_axis[j], range=model.jnt_range[j],
                               limited=(mujoco.mjtLimited.mjLIMITED_TRUE if model.jnt_limited[j]
                                        else mujoco.mjtLimited.mjLIMITED_FALSE))
                joints.append(j)
            parent = body
        parent.add_site(name=site, pos=model.site_pos[self.site], quat=model.site_quat[self.site])
        self.model = spec.compile()
        # the site's pose is refreshed from the scene's: never folded into its body's frame
        self.model.site_sameframe[:] = mujoco.mjtSameFrame.mjSAMEFRAME_NONE
        #: the chain's joint names (with the robot's prefix), in its own order
        self.joints = tuple(model.joint(j).name for j in joints)
        self._scene_qadr = np.array([model.jnt_qposadr[j] for j in joints], dtype=int)
        self._site = self.model.nsite - 1

    def from_scene(self, qpos: np.ndarray) -> np.ndarray:
        """The chain's q for a scene's ``qpos``, its bodies' and site's poses refreshed."""
        m, c = self.scene_model, self.model
        c.body_pos[1:] = m.body_pos[self.bodies]
        c.body_quat[1:] = m.body_quat[self.bodies]
        c.site_pos[self._site] = m.site_pos[self.site]
        c.site_quat[self._site] = m.site_quat[self.site]
        return qpos[self._scene_qadr].astype(float)


class JointBox(Limit):
    """The joints' ranges and speeds as one box on the step, for a chain of hinges and
    slides: ``gain`` of the way to a range's end at most (mink's ConfigurationLimit) and
    ``speed`` [rad/s or m/s] per degree of freedom (mink's VelocityLimit; inf: none).

    The same feasible set as the two limits, in half the rows: DAQP returns the same
    solution, bit for bit (tests/sim/test_control.py), a sixth sooner.
    """

    def __init__(self, model: mujoco.MjModel, speed: np.ndarray, gain: float = 0.95):
        limited = model.jnt_limited.astype(bool)
        self.lower = np.where(limited, model.jnt_range[:, 0], -mujoco.mjMAXVAL)
        self.upper = np.where(limited, model.jnt_range[:, 1], mujoco.mjMAXVAL)
        self.speed = np.asarray(speed, dtype=float)
        self.gain = gain
        self.G = np.vstack([np.eye(model.nv), -np.eye(model.nv)])

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float) -> Constraint:
        q = configuration.q
        step = dt * self.speed
        return Constraint(G=self.G, h=np.concatenate([np.minimum(self.gain * (self.upper - q), step),
                                                      np.minimum(self.gain * (q - self.lower), step)]))


class CartesianController:
    """mink IK on the scene's kinematic chain; joint targets go to the position actuators."""

    def __init__(self, scene: Scene, rotation: np.ndarray | None = None, posture_cost: float = 1e-2,
                 rest_timestep: float | None = None):
        self.scene = scene
        m = scene.model
        #: the physics step [s] (the scene's), and the longer one taken while the object
        #: sleeps (``rest_timestep``, a whole number of steps; None: the scene's throughout)
        self.timestep = float(m.opt.timestep)
        self._rest_ratio = 1
        self._object_tree = -1
        if rest_timestep is not None and scene.object is not None:
            self._rest_ratio = max(1, round(rest_timestep / self.timestep))
        if self._rest_ratio > 1:
            self._object_tree = scene.object_tree()
            # the state before a long step, to take it again in short ones if it wakes the object
            self._state = np.empty(mujoco.mj_stateSize(m, _STATE))
        self.rotation = HAND_ROTATION if rotation is None else np.asarray(rotation)
        self._chain = ChainModel(m, scene.effector_site)
        ik = self._chain.model
        self.configuration = mink.Configuration(ik)
        self.frame_task = mink.FrameTask(
            scene.effector_site, "site", position_cost=1.0, orientation_cost=0.5, lm_damping=1e-3
        )
        self.posture_task = mink.PostureTask(ik, cost=posture_cost)
        missing = [j for j in CONTROLLED_JOINTS if ROBOT + j not in self._chain.joints]
        if missing:
            raise ValueError(f"the effector {scene.effector_site!r} does not hang from the joints {missing}")
        # each controlled joint's place in the chain's q and in the scene's actuators
        self._qadr = np.array([ik.jnt_qposadr[ik.joint(ROBOT + j).id] for j in CONTROLLED_JOINTS])
        self._act = np.array([scene.actuator_id(j) for j in CONTROLLED_JOINTS])
        # a slice where the actuators are consecutive (cheaper than fancy indexing per step)
        runs = np.split(self._act, np.flatnonzero(np.diff(self._act) != 1) + 1)
        self._act_index = (slice(int(self._act[0]), int(self._act[-1]) + 1) if len(runs) == 1
                           else self._act)
        # the chain's other joints (a compliant grasp's) follow the physics, frozen in the IK
        controlled_dofs = [int(ik.jnt_dofadr[ik.joint(ROBOT + j).id]) for j in CONTROLLED_JOINTS]
        frozen = [i for i in range(ik.nv) if i not in controlled_dofs]
        self.constraints = [mink.DofFreezingTask(ik, dof_indices=frozen)] if frozen else []
        speed = np.full(ik.nv, np.inf)
        speed[controlled_dofs] = MAX_JOINT_SPEED
        self.limits = [JointBox(ik, speed)]
        limited = [j for j in range(ik.njnt) if ik.jnt_limited[j]]
        self._limited_qadr = np.array([ik.jnt_qposadr[j] for j in limited], dtype=int)
        self._lo = ik.jnt_range[limited, 0] + 1e-6
        self._hi = ik.jnt_range[limited, 1] - 1e-6
        self.reset()
        #: Effector position at the posture the scene was built in (home) [m]
        self.home_position = self.effector_pose()[0]

    def reset(self) -> None:
        """Take the physics' current configuration as the reference and the posture target.

        The reference is clamped into the joint ranges: the physics' soft limits let a
        joint sit a hair outside, which would make the IK's limit constraints infeasible.
        """
        q = self._chain.from_scene(self.scene.data.qpos)
        q[self._limited_qadr] = np.clip(q[self._limited_qadr], self._lo, self._hi)
        self.configuration.update(q)
        self.posture_task.set_target(q)

    def reference_angles(self) -> dict[str, float]:
        """The IK reference's angle [rad] of each controlled joint, by name (no prefix)."""
        q = self.configuration.q
        return {j: float(q[a]) for j, a in zip(CONTROLLED_JOINTS, self._qadr, strict=True)}

    def effector_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Position [m] and rotation matrix of the effector in the IK reference."""
        pose = self.configuration.get_transform_frame_to_world(self.scene.effector_site, "site")
        return pose.translation(), pose.rotation().as_matrix()

    def actual_effector_position(self) -> np.ndarray:
        """Effector position [m] in the simulation (where the arm really is)."""
        return self.scene.data.site(self.scene.effector_site).xpos.copy()

    def _solve(self, position: np.ndarray, rotation: np.ndarray, dt: float = CONTROL_DT) -> np.ndarray:
        self.frame_task.set_target(
            mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(rotation), position)
        )
        # mink.solve_ik without its check of the reference against the joint ranges (a
        # warning the box above never lets fire; its loop over the joints in Python cost
        # a fifth of the solve)
        problem = mink.build_ik(self.configuration, [self.frame_task, self.posture_task], dt,
                                damping=1e-4, limits=self.limits, constraints=self.constraints)
        result = qpsolvers.solve_problem(problem, solver="daqp")
        if not result.found:
            raise mink.NoSolutionFound("daqp")
        vel = result.x / dt
        self.configuration.integrate_inplace(vel, dt)
        return vel

    def _step_physics(self, duration: float) -> None:
        m, d = self.scene.model, self.scene.data
        ctrl = d.ctrl  # one view for the whole period (MjData makes a new one per access)
        start = ctrl[self._act].copy()
        delta = self.configuration.q[self._qadr] - start
        n = max(1, round(duration / self.timestep))
        act = self._act_index
        step = mujoco.mj_step
        # the period's targets at once: start + delta * (k / n), k = 1 .. n (the same
        # correctly rounded division and products as one step at a time)
        ramp = start + delta * (np.arange(1, n + 1) / n)[:, None]
        r = self._rest_ratio
        if r == 1:
            for row in ramp:
                ctrl[act] = row
                step(m, d)
            return
        # While the object sleeps nothing touches it and only the arm moves: r steps are
        # taken as one, toward the target at its end. A long step that wakes it (a touch) is
        # undone and taken again in short steps, so that every contact with the object is
        # integrated at the short step; it then stays short until the object sleeps again.
        asleep, tree, short, long = d.tree_asleep, self._object_tree, self.timestep, self.timestep * r
        state, get, put = self._state, mujoco.mj_getState, mujoco.mj_setState
        k = 0
        try:
            while k < n:
                if asleep[tree] >= 0 and k + r <= n:
                    get(m, d, state, _STATE)
                    m.opt.timestep = long
                    ctrl[act] = ramp[k + r - 1]
                    step(m, d)
                    if asleep[tree] >= 0:
                        k += r
                        continue
                    put(m, d, state, _STATE)  # woken: from before the touch, at the short step
                m.opt.timestep = short
                ctrl[act] = ramp[k]
                step(m, d)
                k += 1
        finally:
            m.opt.timestep = short

    def _track(self, targets, rotation: np.ndarray | None, on_step) -> None:
        """One IK solve and one control period of physics per target position [m]."""
        rot = self.rotation if rotation is None else rotation
        for target in targets:
            self._solve(target, rot)
            self._step_physics(CONTROL_DT)
            if on_step is not None:
                on_step()

    def move_to(self, position, duration: float, rotation: np.ndarray | None = None,
                on_step=None) -> None:
        """Move the effector along a minimum-jerk straight line to ``position`` in ``duration`` [s]."""
        start, _ = self.effector_pose()
        goal = np.asarray(position, dtype=float)
        steps = max(1, round(duration / CONTROL_DT))
        self._track((start + (goal - start) * min_jerk(k / steps) for k in range(1, steps + 1)),
                    rotation, on_step)

    def move_velocity(self, velocity, duration: float, rotation: np.ndarray | None = None,
                      on_step=None, x_stop: float | None = None) -> None:
        """Move the effector target at a constant Cartesian ``velocity`` [m/s] for ``duration`` [s].

        ``x_stop`` [m]: the target stops there (the end of the arm's reach), time runs on.
        """
        start, _ = self.effector_pose()
        v = np.asarray(velocity, dtype=float)

        def targets():
            target = start
            for _ in range(max(1, round(duration / CONTROL_DT))):
                target = target + v * CONTROL_DT
                if x_stop is not None:
                    target[0] = min(target[0], x_stop)
                yield target

        self._track(targets(), rotation, on_step)

    def hold(self, duration: float, on_step=None) -> None:
        """Keep the current reference for ``duration`` [s] while the physics steps."""
        for _ in range(max(1, round(duration / CONTROL_DT))):
            self._step_physics(CONTROL_DT)
            if on_step is not None:
                on_step()

    def settle(self, position, rotation: np.ndarray | None = None, iterations: int = 25,
               posture_cost: float | None = None) -> TrackingError:
        """Solve the IK reference toward a fixed target (no physics) and report the error.

        ``posture_cost``: the posture task's cost for this solve only (None: the
        controller's own); the reachability check passes ``REACH_POSTURE_COST``.
        """
        rot = self.rotation if rotation is None else rotation
        goal = np.asarray(position, dtype=float)
        if posture_cost is None:
            return self._settle(goal, rot, iterations)
        saved = self.posture_task.cost.copy()
        self.posture_task.set_cost(posture_cost)
        try:
            return self._settle(goal, rot, iterations)
        finally:
            self.posture_task.cost[:] = saved

    def _settle(self, goal: np.ndarray, rot: np.ndarray, iterations: int) -> TrackingError:
        for i in range(iterations):
            self._solve(goal, rot, SETTLE_DT)
            # well inside the tolerance: the IK converges geometrically from here on, so
            # the remaining iterations would not change the verdict (5 of 25 saved or more)
            if i % 4 == 3:
                err = self.tracking_error(goal, rot)
                if (err.position < SETTLE_EARLY * POSITION_TOLERANCE
                        and err.orientation < SETTLE_EARLY * ORIENTATION_TOLERANCE):
                    return err
        return self.tracking_error(goal, rot)

    def tracking_error(self, position, rotation: np.ndarray | None = None) -> TrackingError:
        rot = self.rotation if rotation is None else rotation
        p, r = self.effector_pose()
        dr = r.T @ rot
        angle = float(np.arccos(np.clip((np.trace(dr) - 1.0) / 2.0, -1.0, 1.0)))
        return TrackingError(float(np.linalg.norm(p - np.asarray(position))), angle)
