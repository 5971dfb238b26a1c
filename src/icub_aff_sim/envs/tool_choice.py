"""``icub_aff_sim/ToolChoice-v0``: the paper's question as a decision: given an object and a
goal (an action and the effect bins wanted), choose the manipulator.

Observation: the object's 12 network descriptors (shapes.py), the goal's action (0-3) and
its effect bins (x, y), each 0-4: the network's effect edges, -6, -2.5, 2.5, 6 cm
(learning/network.EFFECT_EDGES, docs/reference.md section 6; they are fixed, not learned,
so no trained network is needed). Action: the index of a manipulator of the catalog: the
three postures, the three tools, then a run's generated family. ``step`` simulates the
chosen manipulator's trial (not a prediction) and rewards 1.0 when both effect bins are
the goal's, else 0.0. Goals are cells of the real robot's effects (its mean effect per
manipulator, object and action, docs/reference.md section 8), or with ``run=`` the effects
of that run's ok trials, so every goal is one some manipulator reached.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..core.names import OBJECTS
from ..learning.network import EFFECT_EDGES
from ..models.catalog import ToolCatalog
from .shapes import ShapeDescriptors, descriptor_box
from .trials import ACTIONS, Trials, check_options, manipulator_names

N_BINS = len(EFFECT_EDGES) + 1


def effect_bins(effect) -> tuple[int, int]:
    """The (x, y) effect bins of an effect [m], as the network bins it (left-closed);
    a NaN effect (a trial that did not end) is bin -1."""
    out = []
    for e in effect:
        out.append(int(np.searchsorted(np.asarray(EFFECT_EDGES), e, side="right"))
                   if np.isfinite(e) else -1)
    return out[0], out[1]


def real_goals() -> list[tuple[str, int, tuple[int, int]]]:
    """(object, action index, effect bins) of every cell of the real robot's effects."""
    from ..analysis.fidelity import real_effects

    labels = [a.label for a in ACTIONS]
    return sorted({(obj, labels.index(action), effect_bins((cell.mean_dx, cell.mean_dy)))
                   for (_, obj, action), cell in real_effects().items()})


def run_goals(run) -> list[tuple[str, int, tuple[int, int]]]:
    """(object, action index, effect bins) of every ok trial of ``run``."""
    from ..storage.rundir import as_run
    from ..storage.schema import ok_trials

    labels = [a.label for a in ACTIONS]
    table = ok_trials(as_run(run).require_run().trials())
    return sorted({(r["object"], labels.index(r["action"]), effect_bins((r["dx"], r["dy"])))
                   for r in table.select(["object", "action", "dx", "dy"]).to_pylist()})


class ToolChoiceEnv(gym.Env):
    """Choose a manipulator for a goal; see the module docstring.

    Args:
        run: a campaign run: its noise, its physics step, its catalog (the family's tools
            too), its ok trials' effects as the goals and its views (when it holds them) for the
            descriptors. None: the paper's noise, the built-in manipulators, the real
            robot's cells as goals, descriptors rendered on first use.
        views: a views folder for the descriptors (default: the run's, if any).
        render_mode: None or "rgb_array" (the left eye's view after the trial).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(self, run: Path | str | None = None, views: Path | str | None = None,
                 render_mode: str | None = None):
        if render_mode not in (None, "rgb_array"):
            raise gym.error.UnsupportedMode(f"render_mode {render_mode!r}; known: rgb_array")
        self.render_mode = render_mode
        noise, catalog, physics = None, ToolCatalog.builtin(), None
        if run is not None:
            from ..pipeline.replay import run_config
            from ..storage.rundir import RunDir

            config = run_config(Path(run))
            noise, catalog, physics = config.noise, ToolCatalog.of_run(run), config.physics
            if views is None and RunDir(Path(run)).views.table.exists():
                views = run
            self.goals = run_goals(run)
        else:
            self.goals = real_goals()
        self.trials = Trials(noise, catalog, physics)
        self.shapes = ShapeDescriptors(views, catalog)
        self.manipulators = manipulator_names(catalog)
        self.observation_space = spaces.Dict({
            "object": descriptor_box(),
            "action": spaces.Discrete(len(ACTIONS)),
            "goal": spaces.MultiDiscrete([N_BINS, N_BINS]),
        })
        self.action_space = spaces.Discrete(len(self.manipulators))
        self._goal = None
        self._last = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = check_options(options, ("object", "action", "goal"))
        obj, action, goal = self.goals[int(self.np_random.integers(len(self.goals)))]
        obj = options.get("object", obj)
        if obj not in OBJECTS:
            raise ValueError(f"unknown object {obj!r}; known: {', '.join(OBJECTS)}")
        action = options.get("action", action)
        if not (isinstance(action, (int, np.integer)) and 0 <= action < len(ACTIONS)):
            raise ValueError(f"goal action must be an integer 0-3, got {action!r}")
        goal = tuple(options.get("goal", goal))
        if not (len(goal) == 2 and all(isinstance(b, (int, np.integer)) and 0 <= b < N_BINS
                                       for b in goal)):
            raise ValueError(f"goal must be 2 effect bins, each 0-{N_BINS - 1}, got {goal!r}")
        spec = self.trials.episode_spec(self.np_random, self.manipulators[0], obj,
                                        ACTIONS[int(action)])
        self._goal = (spec, int(action), (int(goal[0]), int(goal[1])))
        self._last = (spec.manipulator, obj)
        if self.render_mode is not None:  # the scene as the trial starts, for render()
            from ..sim.noise import draw_noise

            runner = self.trials.runner
            runner.set_up(spec, draw_noise(spec, runner.noise, runner.catalog))
        return self._observation(), {}

    def _observation(self) -> dict:
        spec, action, goal = self._goal
        return {"object": self.shapes.of(spec.object, spec.seed),
                "action": np.int64(action), "goal": np.array(goal, dtype=np.int64)}

    def step(self, action):
        if self._goal is None:
            raise gym.error.ResetNeeded("call reset before step")
        if not (np.ndim(action) == 0 and np.issubdtype(np.asarray(action).dtype, np.integer)
                and 0 <= int(action) < len(self.manipulators)):
            raise gym.error.InvalidAction(
                f"action must be a manipulator index 0-{len(self.manipulators) - 1} "
                f"({', '.join(self.manipulators)}), got {action!r}")
        spec, _, goal = self._goal
        man = self.manipulators[int(action)]
        spec = replace(spec, manipulator=man,
                       trial_id=spec.trial_id.replace(self.manipulators[0], man, 1))
        result = self.trials.runner.run(spec)
        bins = effect_bins(result.effect)
        obs = self._observation()
        self._goal, self._last = None, (man, spec.object)
        reward = 1.0 if bins == goal else 0.0
        return obs, reward, True, False, {"row": result.row(), "bins": bins,
                                          "manipulator": man}

    def render(self):
        """The left eye's image of the last trial's scene as it ended (rgb_array)."""
        if self.render_mode != "rgb_array" or self._last is None:
            return None
        import mujoco

        scene = self.trials.runner.scene(*self._last)[0]
        with mujoco.Renderer(scene.model, 240, 320) as renderer:
            from ..sim.scene import EYE_CAMERA

            renderer.update_scene(scene.data, camera=EYE_CAMERA)
            return renderer.render().copy()


__all__ = ["ToolChoiceEnv", "effect_bins", "real_goals", "run_goals"]
