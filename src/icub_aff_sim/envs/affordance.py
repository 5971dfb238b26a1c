"""``icub_aff_sim/Affordance-v0``: one episode is one trial of the 2017 experiment.

``reset`` places the object with the trial's noise (sim/noise.draw_noise) and observes the
manipulator's and the object's 12 network descriptors (shapes.py), the robot's estimate
of the object's position and, with ``images=True``, the left eye's 240x320 image;
``step({"action": A, "offset": (dx, dy)})`` runs the whole action A (0-3: tapFromRight,
tapFromLeft, draw, push) with the approach moved by ``offset`` [m] beyond the trial's
own noise, and returns the effect along the action's intended direction [m] as the
reward, ``terminated=True`` and the trial's row (as ``collect`` writes it) in
``info["row"]``. docs/envs.md has examples.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..config import NoiseConfig, PhysicsConfig
from ..models.catalog import ToolCatalog
from ..models.eye import EYE_IMAGE_SIZE
from ..sim.noise import draw_noise
from ..sim.scene import EYE_CAMERA, TABLE_X, TABLE_Y, TABLE_Z
from ..sim.spec import TrialSpec
from .shapes import ShapeDescriptors, descriptor_box
from .trials import ACTIONS, Trials, check_options, displacement_along

#: How far an action's offset may move the approach [m], in x and in y: the trial's own
#: offsets are within a few mm (docs/calibration/noise.md), and a 5 cm shift already takes
#: many approaches past the safety limits (sim/actions.SafetyLimits), which the robot
#: checks before acting: such a trial is ``unsafe`` and moves nothing.
OFFSET_LIMIT = 0.05
WIDTH, HEIGHT = EYE_IMAGE_SIZE


#: Where the robot's estimate of an object may lie [m]: over the table top (the noise's
#: regions lie well inside it), at the table's height.
POSITION_LOW = np.array([TABLE_X[0], TABLE_Y[0], TABLE_Z - 0.05])
POSITION_HIGH = np.array([TABLE_X[1], TABLE_Y[1], TABLE_Z + 0.05])


class AffordanceEnv(gym.Env):
    """One trial per episode; see the module docstring.

    Args:
        views: a views folder (or a run holding one) for the descriptors; None renders
            each shape once on first use (shapes.py).
        images: observe the left eye's image (rendering costs ~20 ms a reset).
        noise: the trials' noise (default: the paper's, config.NoiseConfig()).
        catalog: the manipulators (default: the built-in ones).
        render_mode: None or "rgb_array" (the left eye's view of the scene).
        physics: the physics step (default: config.PhysicsConfig(), 2 ms); a campaign
            trial (``options={"run": ...}``) runs with its run's.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(self, views: Path | str | None = None, images: bool = False,
                 noise: NoiseConfig | None = None, catalog: ToolCatalog | None = None,
                 render_mode: str | None = None, physics: PhysicsConfig | None = None):
        if render_mode not in (None, "rgb_array"):
            raise gym.error.UnsupportedMode(f"render_mode {render_mode!r}; known: rgb_array")
        self.render_mode = render_mode
        self.images = bool(images)
        self.trials = Trials(noise, catalog, physics)
        self.shapes = ShapeDescriptors(views, self.trials.catalog)
        obs = {"manipulator": descriptor_box(), "object": descriptor_box(),
               "position": spaces.Box(POSITION_LOW, POSITION_HIGH, (3,), np.float64)}
        if self.images:
            obs["image"] = spaces.Box(0, 255, (HEIGHT, WIDTH, 3), np.uint8)
        self.observation_space = spaces.Dict(obs)
        self.action_space = spaces.Dict({
            "action": spaces.Discrete(len(ACTIONS)),
            "offset": spaces.Box(-OFFSET_LIMIT, OFFSET_LIMIT, (2,), np.float64),
        })
        self._spec: TrialSpec | None = None
        self._runner = self.trials.runner
        self._renderers: dict = {}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = check_options(options, ("manipulator", "object", "run", "trial_id"))
        if "run" in options:
            if "manipulator" in options or "object" in options:
                raise ValueError('reset options "run" and "trial_id" name the trial: '
                                 'leave out "manipulator" and "object"')
            trial = self.trials.campaign_trial(options["run"], options["trial_id"])
            self._spec, self._runner = trial.spec, trial.runner
        else:
            self._spec = self.trials.episode_spec(self.np_random, options.get("manipulator"),
                                                  options.get("object"))
            self._runner = self.trials.runner
        self._drawn = draw_noise(self._spec, self._runner.noise, self._runner.catalog)
        if self.images or self.render_mode is not None:
            self._runner.set_up(self._spec, self._drawn)
        return self._observation(), {"trial_id": self._spec.trial_id}

    def step(self, action):
        if self._spec is None:
            raise gym.error.ResetNeeded("call reset before step")
        index, offset = self.parse_action(action)
        act = ACTIONS[index]
        spec = replace(self._spec, action=act.label)
        if spec.action != self._spec.action:  # the id names the action the trial ran
            spec = replace(spec, trial_id=f"{self._spec.trial_id}@{act.label}")
        drawn = self._drawn
        if offset is not None:
            o = drawn.offset
            drawn = replace(drawn, offset=(o[0] + offset[0], o[1] + offset[1], o[2]))
        result = self._runner.run(spec, drawn=drawn)
        row = result.row()
        self._spec = None  # one trial per episode
        self._last_scene = (spec.manipulator, spec.object, self._runner)
        reward = displacement_along(act, result.effect)
        return self._observation(spec, drawn), reward, True, False, {"row": row}

    def parse_action(self, action) -> tuple[int, tuple[float, float] | None]:
        """(action index, offset or None), refusing what the action space does not hold
        (gymnasium.error.InvalidAction, saying what)."""
        if not isinstance(action, dict) or "action" not in action:
            raise gym.error.InvalidAction(f'an action is a dict with the key "action" (0-3), '
                                          f'got {action!r}')
        extra = sorted(set(action) - {"action", "offset"})
        if extra:
            raise gym.error.InvalidAction(f"unknown action keys {extra}; known: action, offset")
        index = action["action"]
        if not (np.ndim(index) == 0 and np.issubdtype(np.asarray(index).dtype, np.integer)
                and 0 <= int(index) < len(ACTIONS)):
            raise gym.error.InvalidAction(
                f"action must be an integer 0-3 ({', '.join(a.label for a in ACTIONS)}), "
                f"got {index!r}")
        if "offset" not in action or action["offset"] is None:
            return int(index), None
        offset = np.asarray(action["offset"], dtype=np.float64)
        if offset.shape != (2,) or not self.action_space["offset"].contains(offset):
            raise gym.error.InvalidAction(
                f"offset must be 2 numbers within +-{OFFSET_LIMIT} m (x, y), got {action['offset']!r}")
        return int(index), (float(offset[0]), float(offset[1]))

    def _observation(self, spec: TrialSpec | None = None, drawn=None) -> dict:
        spec = spec or self._spec
        drawn = drawn or self._drawn
        catalog = self._runner.catalog
        kind = catalog.manipulator(spec.manipulator).kind
        obs = {
            "manipulator": self.shapes.of(spec.manipulator, spec.seed, catalog=catalog),
            "object": self.shapes.of(spec.object, spec.seed, kind, catalog),
            "position": np.array(drawn.estimated_centre, dtype=np.float64),
        }
        if self.images:
            obs["image"] = self._eye(spec.manipulator, spec.object, self._runner)
        return obs

    def _eye(self, manipulator: str, obj: str, runner) -> np.ndarray:
        import mujoco

        scene = runner.scene(manipulator, obj)[0]
        key = id(scene)
        if key not in self._renderers:
            self._renderers[key] = mujoco.Renderer(scene.model, HEIGHT, WIDTH)
        renderer = self._renderers[key]
        renderer.update_scene(scene.data, camera=EYE_CAMERA)
        return renderer.render().copy()

    def render(self):
        """The left eye's image of the episode's scene as it is now (rgb_array)."""
        if self.render_mode != "rgb_array":
            return None
        spec = self._spec
        if spec is not None:
            return self._eye(spec.manipulator, spec.object, self._runner)
        if getattr(self, "_last_scene", None) is None:
            return np.zeros((HEIGHT, WIDTH, 3), np.uint8)
        return self._eye(*self._last_scene)

    def close(self):
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()


__all__ = ["OFFSET_LIMIT", "AffordanceEnv"]
