"""Transfer: what one run's networks teach, asked of another run (a simulated run of the
real robot's, say) -> Transfer.

Per pair of kinds both runs have, A's networks on B's rows beside the action-only
baseline and B's own networks; A's tool selection on B's views beside B's own and B's
measured success; and what limits the transfer: where A's hand-trained network puts
each run's manipulators and how the two runs' effect bins compare cell by cell.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa

from .. import __version__
from ..config import LearningConfig
from ..core.names import MANIPULATORS, TOOLS, Action
from ..storage.rundir import RunDir, as_run
from ..storage.schema import ok_trials
from .cache import model_path, trained_network
from .metrics import effect_bins, measured_success_counts, selection_scores
from .network import AffordanceNetwork
from .rows import LearningData, RowCounts, learning_data, manipulator_views, object_views
from .scores import Scores, figures
from .settings import SettingsRecord, resolve_settings

#: (train kind)_(test kind) pairs of a transfer, in report order.
PAIRS: tuple[str, ...] = ("hand_hand", "hand_tool", "tool_hand", "tool_tool")
TRANSFER_FORMAT_VERSION = 1


@dataclass(frozen=True)
class EffectCell:
    """One manipulator and action of both runs: each run's share of ok trials per effect
    bin of dx and of dy, and their overlap (1 - total variation distance) per axis."""

    train_x: list[float]
    test_x: list[float]
    overlap_x: float
    train_y: list[float]
    test_y: list[float]
    overlap_y: float

    def to_json(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Transfer:
    """The result of transfer_runs (RUN_A/report/transfer-<name of B>.json).

    ``pairs``: per pair (PAIRS) A's network's Scores on B's rows (with bins per action);
    ``references``: B's own network's on the same rows; None where a run lacks the kind.
    ``success_counts``: {action: {tool: (successes, ok trials)}} of B's classic tools.
    ``manipulator_cells``: {"train" | "test": {manipulator: share per component cell}};
    ``looks_like``: {B's manipulator: {A's posture: overlap of their cells}}.
    """

    train: str
    test: str
    settings: SettingsRecord
    train_rows: RowCounts
    test_rows: RowCounts
    pairs: dict[str, Scores | None]
    references: dict[str, Scores | None]
    selection: dict[str, dict | None]
    reference_selection: dict[str, dict | None]
    success_counts: dict[str, dict[str, tuple[int, int]]]
    manipulator_cells: dict[str, dict[str, list[float]]]
    looks_like: dict[str, dict[str, float]]
    effect_cells: dict[str, dict[str, EffectCell]]
    not_available: dict[str, str]
    seconds: float
    format_version: int = TRANSFER_FORMAT_VERSION
    package_version: str = __version__

    @property
    def accuracy(self) -> dict[str, float | None]:
        return figures(self.pairs, "accuracy")

    @property
    def baseline_action_only(self) -> dict[str, float | None]:
        return figures(self.pairs, "baseline_action_only")

    @property
    def reference(self) -> dict[str, float | None]:
        return figures(self.references, "accuracy")

    @property
    def measured_success(self) -> dict[str, dict[str, float]]:
        return {act: {m: s / n for m, (s, n) in by.items()}
                for act, by in self.success_counts.items()}

    def to_json(self) -> dict:
        def scores(table: dict[str, Scores | None]) -> dict:
            return {p: None if s is None else s.to_json() for p, s in table.items()}

        return {
            "format_version": self.format_version,
            "package_version": self.package_version,
            "train": self.train,
            "test": self.test,
            "settings": self.settings.to_json(),
            "rows": {"train": self.train_rows.to_json(), "test": self.test_rows.to_json()},
            "accuracy": self.accuracy,
            "accuracy_both_axes": figures(self.pairs, "accuracy_both_axes"),
            "baseline_action_only": self.baseline_action_only,
            "reference": self.reference,
            "reference_baseline_action_only": figures(self.references, "baseline_action_only"),
            "pairs": scores(self.pairs),
            "references": scores(self.references),
            "selection": self.selection,
            "reference_selection": self.reference_selection,
            "measured_success": self.measured_success,
            "measured_success_counts": {act: {m: list(c) for m, c in by.items()}
                                        for act, by in self.success_counts.items()},
            "manipulator_cells": self.manipulator_cells,
            "looks_like": self.looks_like,
            "effect_cells": {m: {a: c.to_json() for a, c in by.items()}
                             for m, by in self.effect_cells.items()},
            "not_available": self.not_available,
            "seconds": self.seconds,
        }


def run_name(run_dir: Path | RunDir) -> str:
    """A run's name: its folder's name."""
    return as_run(run_dir).name


def transfer_path(train_run: Path | RunDir, test_run: Path | RunDir) -> Path:
    """RUN_A/report/transfer-<name of B>.json."""
    return as_run(train_run).transfer_report(as_run(test_run))


def _manipulator_cells(net: AffordanceNetwork, views: dict[str, np.ndarray]) -> dict[str, list]:
    """Per manipulator: the share of its views in each cell of the network's manipulator
    component bins (the block's components depend on the manipulator's features alone)."""
    k = net.n_components
    n_cells = net.component_bins ** k
    out = {}
    for name, v in views.items():
        codes = net.evidence(v, np.zeros_like(v), np.full(len(v), net.actions[0]))[:, 1:1 + k]
        cell = np.ravel_multi_index(tuple(codes.T), (net.component_bins,) * k)
        out[name] = (np.bincount(cell, minlength=n_cells) / len(v)).tolist()
    return out


def _overlap(p: list[float], q: list[float]) -> float:
    """1 - total variation distance of two distributions over the same bins."""
    return float(np.minimum(np.asarray(p), np.asarray(q)).sum())


def _effect_cells(a: LearningData, b: LearningData, edges: tuple[float, ...]
                  ) -> dict[str, dict[str, EffectCell]]:
    """Per manipulator both runs have and action: the share of each run's ok trials in
    each effect bin of dx and of dy, and their overlap per axis."""
    def shares(trials: pa.Table) -> dict[tuple[str, str], tuple[np.ndarray, np.ndarray]]:
        ok = ok_trials(trials)
        m = np.asarray(ok.column("manipulator").to_pylist(), dtype=object)
        act = np.asarray(ok.column("action").to_pylist(), dtype=object)
        bins = effect_bins(np.column_stack([ok.column("dx").to_numpy(zero_copy_only=False),
                                            ok.column("dy").to_numpy(zero_copy_only=False)]),
                           edges)
        out = {}
        for key in set(zip(m, act, strict=True)):
            keep = (m == key[0]) & (act == key[1])
            out[key] = tuple(np.bincount(bins[keep, axis], minlength=len(edges) + 1) / keep.sum()
                             for axis in (0, 1))
        return out

    sa, sb = shares(a.trials), shares(b.trials)
    out: dict[str, dict[str, EffectCell]] = {}
    for m in MANIPULATORS:
        for act in Action:
            key = (m, act.label)
            if key in sa and key in sb:
                (px, py), (qx, qy) = sa[key], sb[key]
                out.setdefault(m, {})[act.label] = EffectCell(
                    px.tolist(), qx.tolist(), _overlap(px, qx),
                    py.tolist(), qy.tolist(), _overlap(py, qy))
    return out


def transfer_runs(train_run: Path | RunDir, test_run: Path | RunDir, *,
                  settings: LearningConfig | None = None, network_args: dict | None = None,
                  **overrides) -> Transfer:
    """Train on ``train_run``'s rows (A), test on ``test_run``'s (B), each run with its own
    views: for each pair of kinds (hand_hand, hand_tool, tool_hand, tool_tool) both runs
    have, the network's accuracy, the action-only baseline trained on the same rows, and
    B's own figure (trained on B's rows of the train kind, tested on the same test rows)
    with its baseline; A's networks' tool selection on B's tool and object views, beside
    B's own hand-trained selection and B's measured success of each tool. Networks are
    cached in A/models (A's as ``evaluate`` names them; B's as
    ``transfer-<name of B>-<kind>_100``, unless B's own evaluate saved them for these
    rows); B is only read. Also says what limits the transfer: where A's hand-trained
    network puts each manipulator of both runs (``manipulator_cells``, ``looks_like``)
    and how the runs' effect bins compare cell by cell (``effect_cells``). Returns the
    result; the caller writes it (transfer_path). The learning settings are A's (its
    ``[learning]``, or ``settings``, with the ``overrides`` that are not None overriding
    them: keys of LearningConfig), for both runs' rows."""
    start = time.perf_counter()
    for run in (train_run, test_run):
        as_run(run).require_run()  # a file, a published-format folder: one line
    resolved = resolve_settings(train_run, settings, network_args, **overrides)
    cfg, network_args = resolved.config, resolved.network_args
    a = learning_data(train_run, cfg)
    b = learning_data(test_run, cfg, write_cache=False)
    name_b = run_name(test_run)
    edges = tuple(resolved.hyperparameters["effect_edges"])
    pairs: dict[str, Scores | None] = dict.fromkeys(PAIRS)
    references: dict[str, Scores | None] = dict.fromkeys(PAIRS)
    not_available: dict[str, str] = {}

    def network(data: LearningData, kind: str) -> AffordanceNetwork:
        rows = data.usable(kind)
        if data is a:
            return trained_network(train_run, f"{kind}_100", rows, network_args)
        # B's own network: the one B's evaluate saved when it was trained on these rows
        return trained_network(train_run, f"transfer-{name_b}-{kind}_100", rows, network_args,
                               elsewhere=model_path(test_run, f"{kind}_100"))

    for pair in PAIRS:
        train_kind, test_kind = pair.split("_")
        train, own, test = a.usable(train_kind), b.usable(train_kind), b.usable(test_kind)
        if test is None:
            not_available[pair] = f"{test_run} has no ok {test_kind} trials"
            continue
        if train is None:
            not_available[pair] = f"{train_run} has no ok {train_kind} trials"
        else:
            pairs[pair] = Scores.of(network(a, train_kind), train, test,
                                    f"models/{train_kind}_100.json", bins=True)
        if own is None:
            not_available[f"reference_{pair}"] = f"{test_run} has no ok {train_kind} trials"
        else:
            net = network(b, train_kind)
            ours = model_path(train_run, f"transfer-{name_b}-{train_kind}_100")
            references[pair] = Scores.of(net, own, test, str(
                ours if ours.exists() else model_path(test_run, f"{train_kind}_100")))

    selection: dict[str, dict | None] = {}
    reference_selection: dict[str, dict | None] = {}
    tools, objects = manipulator_views(b.views, "tool"), object_views(b.views, "tool")
    for name in ("hand_tool", "tool_tool"):
        kind = name.split("_")[0]
        selection[name] = reference_selection[name] = None
        if not tools or not objects:
            not_available[f"selection_{name}"] = (f"{test_run} has no "
                                                  f"{'tool' if not tools else 'object'} views")
            continue
        if a.usable(kind) is not None:
            selection[name] = selection_scores(network(a, kind), tools, objects)
        else:
            not_available[f"selection_{name}"] = f"{train_run} has no ok {kind} trials"
        if b.usable(kind) is not None:
            reference_selection[name] = selection_scores(network(b, kind), tools, objects)

    # what limits a transfer: where the hand-trained network puts each run's manipulators
    # (B's tool that falls in the cells of A's straight hand is predicted to act like it),
    # and how far apart the runs' effects are, cell by cell
    cells: dict[str, dict] = {}
    looks_like: dict[str, dict[str, float]] = {}
    if a.usable("hand") is not None:
        net = network(a, "hand")
        cells = {"train": _manipulator_cells(net, manipulator_views(a.views, "hand")),
                 "test": _manipulator_cells(net, {**manipulator_views(b.views, "hand"),
                                                  **manipulator_views(b.views, "tool")})}
        looks_like = {m: {p: _overlap(c, cp) for p, cp in cells["train"].items()}
                      for m, c in cells["test"].items()}
    effect_cells = _effect_cells(a, b, edges)

    counts = measured_success_counts(b.trials, edges)
    tool_counts = {act: {m: c for m, c in by.items() if m in TOOLS} for act, by in counts.items()}
    tool_counts = {act: by for act, by in tool_counts.items() if by}

    return Transfer(
        train=str(train_run), test=str(test_run), settings=resolved.record(),
        train_rows=RowCounts.of(a), test_rows=RowCounts.of(b),
        pairs=pairs, references=references,
        selection=selection, reference_selection=reference_selection,
        success_counts=tool_counts, manipulator_cells=cells, looks_like=looks_like,
        effect_cells=effect_cells, not_available=not_available,
        seconds=round(time.perf_counter() - start, 3),
    )


__all__ = ["PAIRS", "EffectCell", "Transfer", "run_name", "transfer_path", "transfer_runs"]
