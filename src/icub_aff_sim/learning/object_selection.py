"""Tool selection per object: which tool the tool-tool network selects for each object and action, beside the measured success.

The 2016 tool dataset's question (docs/tools2016.md): with 11 objects, which of the stick,
rake and hook does the network trained on every tool trial pick for this object and this
action, and does the simulator's measured success agree. The score is the strict
criterion's (docs/reference.md section 7) over every view of the tool x the views of that
object; the measured success the share of the ok trials of that cell whose effect reached
the action's strict bins (learning.metrics.measured_success_counts).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc

from ..config import LearningConfig
from ..core.names import ACTION_NAMES, OBJECTS, TOOLS
from ..storage.rundir import RunDir
from .cache import trained_network
from .metrics import measured_success_counts, selection_scores
from .rows import learning_data, manipulator_views, object_views
from .settings import resolve_settings


@dataclass(frozen=True)
class ObjectChoice:
    """One object and action: the tools' scores, their measured success (successes, ok
    trials), the tool the network selects and the tool that succeeded most."""

    object: str
    action: str
    scores: dict[str, float]
    measured: dict[str, tuple[int, int]]

    @property
    def selected(self) -> tuple[str, ...]:
        """The tools of the top score (more than one when the network scores them alike:
        it then does not choose between them)."""
        return _top(self.scores)

    @property
    def best_measured(self) -> tuple[str, ...]:
        """The tools of the top measured success (empty without an ok trial)."""
        return _top({t: k / n for t, (k, n) in self.measured.items() if n})

    def to_json(self) -> dict:
        return {"object": self.object, "action": self.action, "scores": self.scores,
                "measured": {t: list(v) for t, v in self.measured.items()},
                "selected": list(self.selected), "best_measured": list(self.best_measured)}


def _top(values: dict[str, float]) -> tuple[str, ...]:
    """The keys of the largest value, in TOOLS order (ties kept: a tie is no choice)."""
    if not values:
        return ()
    top = max(values.values())
    return tuple(t for t in TOOLS if t in values and values[t] >= top - 1e-9)


@dataclass(frozen=True)
class ObjectSelection:
    """Every object and action of a run's tool trials (ObjectChoice), and how often the
    network's choice is the tool that succeeded most."""

    choices: tuple[ObjectChoice, ...]

    @property
    def agreement(self) -> tuple[int, int, int]:
        """(k, n, ties): of the n choices with an ok trial of some tool, those where the
        network picks one tool (n - ties), k of them a tool that succeeded most."""
        judged = [c for c in self.choices if c.best_measured]
        ties = sum(len(c.selected) > 1 for c in judged)
        k = sum(len(c.selected) == 1 and c.selected[0] in c.best_measured for c in judged)
        return k, len(judged), ties

    def to_json(self) -> dict:
        k, n, ties = self.agreement
        return {"choices": [c.to_json() for c in self.choices], "agreement": [k, n],
                "ties": ties}


def object_selection(run_dir: Path | RunDir, settings: LearningConfig | None = None
                     ) -> ObjectSelection | None:
    """The tool-tool network's choice per object and action (None when the run has no
    ok tool trials or no views of tools)."""
    resolved = resolve_settings(run_dir, settings, None)
    data = learning_data(run_dir, resolved.config)
    tools = manipulator_views(data.views, "tool")
    if data.tool is None or not tools:
        return None
    net = trained_network(run_dir, "tool_100", data.tool, resolved.network_args)
    edges = tuple(resolved.hyperparameters["effect_edges"])
    trials = data.trials
    choices = []
    for obj in [o for o in OBJECTS if o in data.trial_objects]:
        views = object_views(data.views, "tool", only=obj)
        if obj not in views:
            continue
        scores = selection_scores(net, tools, views)
        of_obj = trials.filter(pc.equal(trials.column("object"), pa.scalar(obj)))
        measured = measured_success_counts(of_obj, edges)
        for action in ACTION_NAMES:
            counts = measured.get(action, {})
            choices.append(ObjectChoice(obj, action, scores[action],
                                        {t: counts[t] for t in tools if t in counts}))
    return ObjectSelection(tuple(choices))


__all__ = ["ObjectChoice", "ObjectSelection", "object_selection"]
