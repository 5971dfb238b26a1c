"""What the environments share about a trial: the action indices, the run a trial comes
from, the spec and noise of an episode, and bad options said in gymnasium's terms.

An episode is a trial (sim/trial.TrialRunner): its seed comes from the environment's
random generator (``reset(seed=...)``) or, with ``{"run": RUN, "trial_id": ID}``, is the
campaign trial's own (pipeline/campaign.trial_specs), so its rows are the run's.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import NoiseConfig, PhysicsConfig
from ..core.errors import IcubAffSimError
from ..core.names import MANIPULATORS, OBJECTS, Action
from ..models.catalog import ToolCatalog
from ..sim.spec import TrialSpec
from ..sim.trial import TrialRunner

#: The action of index i of a Discrete(4): the published ids minus one.
ACTIONS: tuple[Action, ...] = tuple(sorted(Action, key=lambda a: a.value))
#: Each action's intended direction of the object's motion in the table plane (root frame:
#: x toward the robot, y to its left): the plans of sim/actions.py roll the effector so.
INTENDED: dict[Action, tuple[float, float]] = {
    Action.TAP_FROM_RIGHT: (0.0, -1.0), Action.TAP_FROM_LEFT: (0.0, 1.0),
    Action.DRAW: (1.0, 0.0), Action.PUSH: (-1.0, 0.0),
}
#: Seeds an episode draws for its trial: below 2**63, as campaign.trial_seed's.
SEED_LIMIT = 2**63 - 1


@dataclass
class CampaignTrial:
    """A campaign trial to reproduce: its spec and the runner of its run."""

    spec: TrialSpec
    runner: TrialRunner


class Trials:
    """The runners of an environment: its own (``noise``, ``catalog``, ``physics``) and one
    per run a reset named, each with the run's noise, catalog and physics step."""

    def __init__(self, noise: NoiseConfig | None = None, catalog: ToolCatalog | None = None,
                 physics: PhysicsConfig | None = None):
        self.runner = TrialRunner(noise, catalog, physics)
        self._runs: dict[Path, tuple[object, TrialRunner]] = {}

    @property
    def catalog(self) -> ToolCatalog:
        return self.runner.catalog

    def campaign_trial(self, run, trial_id) -> CampaignTrial:
        """The trial ``trial_id`` of the campaign run ``run``; ValueError when either is not."""
        from ..pipeline.replay import run_config, trial_spec

        root = Path(run).resolve()
        try:
            if root not in self._runs:
                config = run_config(root)
                self._runs[root] = (config, TrialRunner(config.noise, ToolCatalog.of_run(root),
                                                        config.physics))
            config, runner = self._runs[root]
            return CampaignTrial(trial_spec(config, str(trial_id)), runner)
        except IcubAffSimError as exc:
            raise ValueError(f"options run={str(run)!r}, trial_id={trial_id!r}: {exc}") from None

    def episode_spec(self, rng: np.random.Generator, manipulator: str | None, obj: str | None,
                     action: Action | None = None) -> TrialSpec:
        """A new trial of ``manipulator`` and ``obj`` (each drawn from ``rng`` when None)
        with a seed drawn from ``rng``; ValueError for a name the catalog does not know."""
        names = manipulator_names(self.catalog)
        if manipulator is None:
            manipulator = names[int(rng.integers(len(names)))]
        elif manipulator not in names:
            raise ValueError(f"unknown manipulator {manipulator!r}; known: {', '.join(names)}")
        if obj is None:
            obj = tuple(OBJECTS)[int(rng.integers(len(OBJECTS)))]
        elif obj not in OBJECTS:
            raise ValueError(f"unknown object {obj!r}; known: {', '.join(OBJECTS)}")
        action = action or ACTIONS[0]
        seed = int(rng.integers(SEED_LIMIT))
        return TrialSpec(f"{manipulator}-{obj}-env-{seed}", manipulator, obj, action.label, 0, seed)


def manipulator_names(catalog: ToolCatalog) -> tuple[str, ...]:
    """The catalog's manipulators: the postures, the built-in tools, its generated family."""
    return (*MANIPULATORS, *catalog.family_names)


def check_options(options: dict | None, allowed: tuple[str, ...]) -> dict:
    """``options`` (None: none), refusing keys the environment does not read (ValueError)."""
    options = dict(options or {})
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise ValueError(f"unknown reset options {unknown}; known: {', '.join(allowed)}")
    if ("run" in options) != ("trial_id" in options):
        raise ValueError('reset options "run" and "trial_id" go together')
    return options


def displacement_along(action: Action, effect: tuple[float, float]) -> float:
    """The effect [m] along the action's intended direction (0 for a trial without an
    effect: not attempted, or unstable)."""
    ux, uy = INTENDED[action]
    value = effect[0] * ux + effect[1] * uy
    return float(value) if np.isfinite(value) else 0.0
