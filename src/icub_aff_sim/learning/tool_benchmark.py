"""The tool benchmark: a run's generated tool family, never trained on, graded.

Per action, every family tool's selection score by the network trained on every hand
trial beside its measured success, summarised by ROC AUC, Spearman correlation and
top-5 precision (metrics.benchmark_summary); the same for the network trained on the
three classic tools, the baseline the paper would have had.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path

from ..config import LearningConfig
from ..core.errors import DatasetError
from ..models.catalog import ToolCatalog
from ..storage.rundir import RunDir
from .cache import trained_network
from .expansion import shape_views
from .metrics import (
    SUCCESS_THRESHOLD,
    BenchmarkSummary,
    benchmark_summary,
    measured_success,
    measured_success_counts,
    selection_scores,
)
from .rows import learning_data, object_views
from .settings import resolve_settings

NETWORKS = {"hand_trained": "models/hand_100.json", "tool_trained": "models/tool_100.json"}


@dataclass(frozen=True)
class ToolScore:
    """One family tool at one action: its scores, measured success and parameters."""

    score: float  # by the hand-trained network
    score_tool_trained: float
    success: float | None  # None: no ok trial of the tool at the action
    trials: int
    parameters: dict  # the generator's parameters of the tool

    def to_json(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class ActionBenchmark:
    """One action of the benchmark: the hand-trained network's summary beside the
    tool-trained one's, and every tool."""

    summary: BenchmarkSummary
    baseline_tool_trained: BenchmarkSummary
    tools: dict[str, ToolScore]

    def to_json(self) -> dict:
        return {**self.summary.to_json(),
                "baseline_tool_trained": self.baseline_tool_trained.to_json(),
                "tools": {n: t.to_json() for n, t in self.tools.items()}}


@dataclass(frozen=True)
class ToolBenchmark:
    """The benchmark of a run's tool family, per action, and how it was made."""

    actions: dict[str, ActionBenchmark]
    tools: int  # how many family tools
    seconds: float
    criterion: str = "strict"
    success_threshold: float = SUCCESS_THRESHOLD

    def to_json(self) -> dict:
        """metrics.json's ``tool_benchmark`` and ``tool_benchmark_settings``."""
        return {"tool_benchmark": {a: e.to_json() for a, e in self.actions.items()},
                "tool_benchmark_settings": {
                    "networks": dict(NETWORKS), "criterion": self.criterion,
                    "success_threshold": self.success_threshold, "tools": self.tools,
                    "seconds": self.seconds}}


def tool_benchmark(run_dir: Path | RunDir, settings: LearningConfig | None = None
                   ) -> ToolBenchmark | None:
    """For a run with a tool family: per action, every family tool's selection score by
    the network trained on every hand trial (strict criterion, over every view of the
    tool x every object view, as in evaluate) beside its measured success (the share of
    its ok trials whose effect reached the action's strict bins); the same for the
    network trained on the three classic tools (``baseline_tool_trained``). None when the
    run has no family."""
    start = time.perf_counter()
    catalog = ToolCatalog.of_run(run_dir)
    names = catalog.family_names
    if not names:
        return None

    cfg = resolve_settings(run_dir, settings).config
    data = learning_data(run_dir, cfg)
    for kind in ("hand", "tool"):
        if getattr(data, kind) is None:
            raise DatasetError(f"{run_dir}: the tool benchmark needs ok {kind} trials to train on")
    present = set(data.views.column("shape").to_pylist())
    unseen = [n for n in names if n not in present]
    if unseen:
        raise DatasetError(f"{run_dir}: the views table has no views of family tools "
                           f"{', '.join(unseen[:5])}{' ...' if len(unseen) > 5 else ''}")
    tools = {n: shape_views(data.views, n)[1] for n in names}
    objects = object_views(data.views, "tool")
    args = cfg.network_args()
    edges = tuple(cfg.effect_edges)
    success = measured_success(data.trials, edges)
    counts = measured_success_counts(data.trials, edges)
    actions = tuple(a for a in success if any(n in success[a] for n in names))
    hand = trained_network(run_dir, "hand_100", data.hand, args)
    tool = trained_network(run_dir, "tool_100", data.tool, args)
    hand_scores = selection_scores(hand, tools, objects, actions, "strict")
    tool_scores = selection_scores(tool, tools, objects, actions, "strict")
    out: dict[str, ActionBenchmark] = {}
    for a in actions:
        truth = {n: success[a][n] for n in names if n in success[a]}
        out[a] = ActionBenchmark(
            benchmark_summary(hand_scores[a], truth), benchmark_summary(tool_scores[a], truth),
            {n: ToolScore(hand_scores[a][n], tool_scores[a][n], truth.get(n),
                          counts[a].get(n, (0, 0))[1], catalog.parameters(n)) for n in names})
    return ToolBenchmark(out, len(names), round(time.perf_counter() - start, 3))


__all__ = ["ActionBenchmark", "ToolBenchmark", "ToolScore", "tool_benchmark"]
