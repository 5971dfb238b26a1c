"""``icub_aff_sim/ToolUse-v0``: continuous control of the working point at the controller's
25 Hz, toward a goal displacement of the object.

The action is the Cartesian velocity of the effector (the hand's, or the held tool's
working point) as a fraction of MAX_SPEED, each component within [-1, 1] (the
normalised range learning libraries expect; action x MAX_SPEED [m/s]); it is integrated over one
control period (sim/control.CONTROL_DT, 40 ms) into the target that the mink controller
tracks (CartesianController.move_to over one period), the target kept above the robot's
safety floor (sim/actions.SafetyLimits.z_min); a zero velocity holds the controller's
reference for the period (CartesianController.hold, no IK solve), as a trial's pause and
settling do. The scene is a trial's (sim/trial.TrialRunner.set_up:
the object placed with its noise, friction, mass, the tool's grasp), settled as a trial
settles before acting. Observation: the effector's and the object's positions [m] and
the goal, a displacement (dx, dy) of the object [m]. Reward: the progress toward the goal
in a step, the decrease of | object displacement - goal | [m] (an episode's rewards add
up to |goal| minus the final distance). The episode terminates when the scene is no
longer a trial's (the object off the table, NaN, a MuJoCo warning: ``info["reason"]``)
and is truncated after TOOL_USE_STEPS steps (gymnasium's TimeLimit).
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from ..config import NoiseConfig
from ..models.catalog import ToolCatalog
from ..sim.actions import safety_limits
from ..sim.control import CONTROL_DT
from ..sim.noise import draw_noise
from ..sim.scene import EYE_CAMERA
from ..sim.trial import SETTLE_TIME, TrialRunner
from .trials import Trials, check_options

#: Fastest the working point's target may move, per axis [m/s]: a trial's plans move it
#: at up to 1.2 m/s (measured: a held tool's return home from far out; a hand's plans
#: stay under 0.6 m/s).
MAX_SPEED = 1.5
#: Where positions lie [m]: the arm reaches under 1 m from its root, and an object is
#: observed until it falls off the table (the episode then ends), within a few metres.
POSITION_LIMIT = 5.0
#: Goal displacements [m]: an object moves at most the table's extent.
GOAL_LIMIT = 1.0
#: A goal drawn when none is given: each component uniform within +-this [m].
GOAL_DRAW = 0.1


class ToolUseEnv(gym.Env):
    """Velocity control of the working point; see the module docstring.

    Args:
        noise: the scenes' noise (default: the paper's, config.NoiseConfig()).
        catalog: the manipulators (default: the built-in ones).
        render_mode: None or "rgb_array" (the left eye's view).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(self, noise: NoiseConfig | None = None, catalog: ToolCatalog | None = None,
                 render_mode: str | None = None):
        if render_mode not in (None, "rgb_array"):
            raise gym.error.UnsupportedMode(f"render_mode {render_mode!r}; known: rgb_array")
        self.render_mode = render_mode
        self.trials = Trials(noise, catalog)
        position = spaces.Box(-POSITION_LIMIT, POSITION_LIMIT, (3,), np.float64)
        self.observation_space = spaces.Dict({
            "effector": position, "object": position,
            "goal": spaces.Box(-GOAL_LIMIT, GOAL_LIMIT, (2,), np.float64)})
        self.action_space = spaces.Box(-1.0, 1.0, (3,), np.float64)
        self.target: np.ndarray | None = None  # the controller's target [m]
        self._renderer = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = check_options(options, ("manipulator", "object", "goal", "run", "trial_id"))
        if "run" in options:
            from ..pipeline.replay import stored_trial

            trial = self.trials.campaign_trial(options["run"], options["trial_id"])
            spec, runner = trial.spec, trial.runner
            if "goal" not in options:
                row = stored_trial(Path(options["run"]), spec.trial_id)
                options["goal"] = (row["dx"], row["dy"])
        else:
            spec = self.trials.episode_spec(self.np_random, options.get("manipulator"),
                                            options.get("object"))
            runner = self.trials.runner
        goal = options.get("goal")
        if goal is None:
            goal = self.np_random.uniform(-GOAL_DRAW, GOAL_DRAW, 2)
        goal = np.asarray(goal, dtype=np.float64)
        if goal.shape != (2,) or not self.observation_space["goal"].contains(goal):
            raise ValueError(f"goal must be a displacement (dx, dy) within +-{GOAL_LIMIT} m, "
                             f"got {options.get('goal')!r}")
        self._runner: TrialRunner = runner
        self.trial, self.goal = spec, goal
        drawn = draw_noise(spec, runner.noise, runner.catalog)
        self.scene, self.controller, _ = runner.set_up(spec, drawn)
        self.controller.reset()
        self._floor = safety_limits(spec.manipulator, runner.catalog).z_min
        reason = self._guarded(lambda: self.controller.hold(SETTLE_TIME))
        self.start = self.scene.object_position()
        self.target = self.controller.effector_pose()[0]
        self._distance = float(np.linalg.norm(goal))
        return self._observation(), {"trial_id": spec.trial_id, "reason": reason}

    def _guarded(self, run) -> str:
        """Run ``run`` with MuJoCo's warnings caught: why the scene stopped being a
        trial's ("" while it is one)."""
        warnings: list[str] = []
        previous = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(warnings.append)
        try:
            run()
        finally:
            mujoco.set_mju_user_warning(previous)
        if warnings:
            return "MuJoCo: " + " | ".join(dict.fromkeys(w.strip() for w in warnings))
        return TrialRunner.instability(self.scene) or ""

    def _observation(self) -> dict:
        return {"effector": self.controller.actual_effector_position(),
                "object": self.scene.object_position(), "goal": self.goal.copy()}

    def effect(self) -> np.ndarray:
        """The object's displacement in the table plane since the episode began [m]."""
        return self.scene.object_position()[:2] - self.start[:2]

    def step(self, action):
        if self.target is None:
            raise gym.error.ResetNeeded("call reset before step")
        v = np.asarray(action, dtype=np.float64)
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            raise gym.error.InvalidAction(f"action must be 3 finite velocities, each within "
                                          f"[-1, 1] x {MAX_SPEED} m/s, got {action!r}")
        v = np.clip(v, -1.0, 1.0) * MAX_SPEED
        if v.any():
            target = self.target + v * CONTROL_DT
            target[2] = max(target[2], self._floor)
            self.target = target
            reason = self._guarded(lambda: self.controller.move_to(target, CONTROL_DT))
        else:  # the controller holds its reference, as a trial's pauses and settling do
            reason = self._guarded(lambda: self.controller.hold(CONTROL_DT))
        effect = self.effect()
        distance = float(np.linalg.norm(effect - self.goal))
        reward = self._distance - distance if np.isfinite(distance) else 0.0
        self._distance = distance
        obs = self._observation()
        if not reason and not self.observation_space.contains(obs):
            reason = "the object left the observed space"
        if reason:  # what the space cannot hold is not observed
            obs = {k: np.clip(np.nan_to_num(o), self.observation_space[k].low,
                              self.observation_space[k].high) for k, o in obs.items()}
            self.target = None
        return obs, float(reward), bool(reason), False, {
            "effect": effect, "distance": distance, "reason": reason}

    def render(self):
        """The left eye's image of the scene as it is now (rgb_array)."""
        if self.render_mode != "rgb_array" or getattr(self, "scene", None) is None:
            return None
        if self._renderer is None or self._renderer_model is not self.scene.model:
            if self._renderer is not None:
                self._renderer.close()
            self._renderer = mujoco.Renderer(self.scene.model, 240, 320)
            self._renderer_model = self.scene.model
        self._renderer.update_scene(self.scene.data, camera=EYE_CAMERA)
        return self._renderer.render().copy()

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


__all__ = ["MAX_SPEED", "ToolUseEnv"]
