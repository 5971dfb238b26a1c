"""The evaluation of a run: the paper's three experiments and tool selection -> Metrics.

Trains (or reuses, cache.py) the networks of the hand/hand and tool/tool experiments
(a seeded split) and of hand/tool (all hand rows, all tool rows), scores them beside
the action-only baselines, and selects tools and postures with the strict and generous
criteria (docs/reference.md section 7); beside them the run's measured success. The
result is metrics.json's content (Metrics.to_json); the caller writes it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path

from .. import __version__
from ..config import LearningConfig
from ..storage.rundir import RunDir
from .cache import trained_network
from .metrics import (
    CRITERIA,
    EXPERIMENTS,
    PAPER_ACCURACY,
    PAPER_SELECTION,
    SELECTIONS,
    measured_success,
    selection_scores,
)
from .rows import (
    MIN_ROWS,
    AffordanceRows,
    RowCounts,
    learning_data,
    manipulator_views,
    object_views,
    split,
)
from .scores import Scores, figures
from .settings import SettingsRecord, resolve_settings
from .tool_benchmark import ToolBenchmark

METRICS_FORMAT_VERSION = 1


@dataclass(frozen=True)
class Metrics:
    """What ``evaluate`` measures on a run (RUN/report/metrics.json).

    ``experiments``: per experiment (EXPERIMENTS) its Scores, None when the run lacks its
    data (the reason under ``not_available``); ``selection`` and ``selection_generous``:
    per selection (SELECTIONS) {action: {manipulator: score}} or None; ``tool_benchmark``:
    a run's tool family graded, when it has one.
    """

    run: str
    settings: SettingsRecord
    rows: RowCounts
    experiments: dict[str, Scores | None]
    measured_success: dict[str, dict[str, float]]
    selection: dict[str, dict | None]
    selection_generous: dict[str, dict | None]
    not_available: dict[str, str]
    chance_per_axis: float
    seconds: float
    tool_benchmark: ToolBenchmark | None = None
    paper_accuracy: dict[str, float] = field(default_factory=lambda: PAPER_ACCURACY)
    paper_selection: dict[str, dict] = field(default_factory=lambda: PAPER_SELECTION)
    format_version: int = METRICS_FORMAT_VERSION
    package_version: str = __version__

    @property
    def accuracy(self) -> dict[str, float | None]:
        return figures(self.experiments, "accuracy")

    @property
    def accuracy_both_axes(self) -> dict[str, float | None]:
        return figures(self.experiments, "accuracy_both_axes")

    @property
    def baseline_action_only(self) -> dict[str, float | None]:
        return figures(self.experiments, "baseline_action_only")

    @property
    def chance_both_axes(self) -> float:
        return self.chance_per_axis**2

    def with_tool_benchmark(self, bench: ToolBenchmark | None) -> Metrics:
        return replace(self, tool_benchmark=bench)

    def to_json(self) -> dict:
        out = {
            "format_version": self.format_version,
            "package_version": self.package_version,
            "run": self.run,
            "settings": self.settings.to_json(),
            "rows": self.rows.to_json(),
            "accuracy": self.accuracy,
            "accuracy_both_axes": self.accuracy_both_axes,
            "baseline_action_only": self.baseline_action_only,
            "experiments": {n: None if e is None else e.to_json()
                            for n, e in self.experiments.items()},
            "measured_success": self.measured_success,
            "selection": self.selection,
            "selection_generous": self.selection_generous,
            "not_available": self.not_available,
            "chance": {"per_axis": self.chance_per_axis, "both_axes": self.chance_both_axes},
            "paper": {"accuracy": self.paper_accuracy, "selection": self.paper_selection},
            "seconds": self.seconds,
        }
        if self.tool_benchmark is not None:
            out.update(self.tool_benchmark.to_json())
        return out


def _pct(fraction: float) -> str:
    return f"{round(fraction * 100):d}"


def evaluate_run(run_dir: Path | RunDir, *, settings: LearningConfig | None = None,
                 network_args: dict | None = None, **overrides) -> Metrics:
    """Run the three experiments and the selection tables on a run; returns the metrics
    (the caller writes them, analysis.report.write_metrics). The learning settings are
    the run's own ``[learning]`` (or ``settings``); ``overrides`` (hand_effect_noise,
    seed, train_fraction, tool_effect_noise, ...: keys of LearningConfig) that are not
    None override them, and metrics.json records which. An experiment whose data the run
    lacks is None, with the reason under ``not_available``."""
    start = time.perf_counter()
    resolved = resolve_settings(run_dir, settings, network_args, **overrides)
    cfg, network_args = resolved.config, resolved.network_args
    seed, train_fraction = cfg.seed, cfg.train_fraction
    data = learning_data(run_dir, cfg)
    hyper = resolved.hyperparameters
    chance_axis = 1.0 / (len(hyper["effect_edges"]) + 1)
    experiments: dict[str, Scores | None] = dict.fromkeys(EXPERIMENTS)
    not_available: dict[str, str] = {}
    pct = _pct(train_fraction)

    def run(name: str, train_name: str, train: AffordanceRows, test: AffordanceRows):
        net = trained_network(run_dir, train_name, train, network_args)
        experiments[name] = Scores.of(net, train, test, f"models/{train_name}.json")

    for kind in ("hand", "tool"):
        name = f"{kind}_{kind}"
        rows = getattr(data, kind)
        if rows is None or len(rows) < MIN_ROWS:
            not_available[name] = (f"the run has no ok {kind} trials" if rows is None else
                                   f"only {len(rows)} {kind} rows (need {MIN_ROWS})")
            continue
        train_idx, test_idx = split(len(rows), train_fraction, seed)
        run(name, f"{kind}_{pct}", rows.subset(train_idx), rows.subset(test_idx))
    if data.hand is not None and data.tool is not None:
        run("hand_tool", "hand_100", data.hand, data.tool)
    else:
        missing = " and ".join(k for k in ("hand", "tool") if getattr(data, k) is None)
        not_available["hand_tool"] = f"the run has no ok {missing} trials"

    selection: dict[str, dict] = {c: dict.fromkeys(SELECTIONS) for c in CRITERIA}
    for name in SELECTIONS:
        train_kind, target_kind = name.split("_")
        rows = getattr(data, train_kind)
        targets = manipulator_views(data.views, target_kind)
        objects = object_views(data.views, target_kind)
        if rows is None:
            not_available[f"selection_{name}"] = f"the run has no ok {train_kind} trials"
            continue
        if not targets or not objects:
            not_available[f"selection_{name}"] = (
                f"the views table has no {target_kind} views" if not targets
                else "the views table has no object views")
            continue
        net = trained_network(run_dir, f"{train_kind}_100", rows, network_args)
        for criterion in CRITERIA:
            selection[criterion][name] = selection_scores(net, targets, objects,
                                                          criterion=criterion)

    return Metrics(
        run=str(Path(run_dir)),
        settings=resolved.record(with_train_fraction=True),
        rows=RowCounts.of(data),
        experiments=experiments,
        measured_success=measured_success(data.trials, tuple(hyper["effect_edges"])),
        selection=selection["strict"],
        selection_generous=selection["generous"],
        not_available=not_available,
        chance_per_axis=chance_axis,
        seconds=round(time.perf_counter() - start, 3),
    )


__all__ = ["METRICS_FORMAT_VERSION", "Metrics", "evaluate_run"]
