"""Pure metrics of the affordance network, as the 2017 paper measured it (docs/reference.md section 7).

Effect prediction accuracy, the action-only baseline (what knowing the action alone
predicts), tool selection with the strict ("two vs three") and generous ("two vs two")
criteria, view-averaged queries, and the measured success of trials (the ground truth
beside a selection). Takes arrays, tables and networks; reads and writes no files.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import pyarrow as pa

from ..core.errors import ConfigError, DatasetError, ModelError
from ..core.names import ACTION_NAMES, MANIPULATORS, Action
from ..storage.schema import ok_trials
from .network import EFFECT_EDGES, AffordanceNetwork
from .rows import AffordanceRows

EXPERIMENTS: tuple[str, ...] = ("hand_hand", "tool_tool", "hand_tool")
SELECTIONS: tuple[str, ...] = ("hand_tool", "tool_tool", "hand_hand")
CRITERIA: tuple[str, ...] = ("strict", "generous")
#: Published accuracies (docs/reference.md section 7), per axis averaged.
PAPER_ACCURACY: dict[str, float] = {"hand_hand": 0.72, "tool_tool": 0.58, "hand_tool": 0.53}
_ONE = {"stick": 1.0, "hook": 1.0, "rake": 1.0}
#: Published tool selection, strict criterion: HT = trained on hands, TT = on tools.
PAPER_SELECTION: dict[str, dict[str, dict[str, float]]] = {
    "hand_tool": {"tapFromRight": dict(_ONE), "tapFromLeft": dict(_ONE),
                  "draw": {"stick": 0.54, "hook": 0.62, "rake": 1.0}, "push": dict(_ONE)},
    "tool_tool": {"tapFromRight": dict(_ONE), "tapFromLeft": dict(_ONE),
                  "draw": {"stick": 0.15, "hook": 0.15, "rake": 0.46}, "push": dict(_ONE)},
}


# --- accuracy ------------------------------------------------------------------------

@dataclass(frozen=True)
class Accuracy:
    """Effect prediction on test rows. ``per_axis`` is the paper's measure: one point per
    correct axis, over 2 x rows; ``both`` counts rows with both axes right."""

    rows: int
    x: float
    y: float
    both: float
    unseen: float  # fraction of test rows whose parent configuration was never trained on

    @property
    def per_axis(self) -> float:
        return (self.x + self.y) / 2.0


def _argmax_credit(p: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """1 where the true bin is the argmax; 1/k where it is one of k tied maxima (the
    expected score of breaking the tie at random): a uniform posterior (an unseen
    parent configuration) scores 1/5, as the paper's code counted it."""
    top = p == p.max(axis=1, keepdims=True)
    return top[np.arange(len(p)), truth] / top.sum(axis=1)


def accuracy(network: AffordanceNetwork, rows: AffordanceRows) -> Accuracy:
    """Accuracy of argmax p(EffectX|...) and argmax p(EffectY|...) against the true bins
    (ties scored by their expected credit, see _argmax_credit)."""
    if len(rows) == 0:
        raise DatasetError("no test rows")
    h, o, a, e = rows.arrays()
    px, py = network.marginals(h, o, a)
    truth = network.effect_bins(e)
    ok_x = _argmax_credit(px, truth[:, 0])
    ok_y = _argmax_credit(py, truth[:, 1])
    seen = network.seen(h, o, a)
    return Accuracy(len(rows), float(ok_x.mean()), float(ok_y.mean()),
                    float((ok_x * ok_y).mean()), float(1.0 - seen.mean()))


# --- selection -----------------------------------------------------------------------

def criterion_met(posteriors: np.ndarray, action: str | int | Action,
                  criterion: str = "strict") -> np.ndarray:
    """Per 5x5 posterior (rows EffectX, columns EffectY), whether it promises the action's
    effect: strict "two vs three" (the two bins on the wanted side beat the other three)
    or generous "two vs two" (they beat the two bins on the other side)."""
    p = np.asarray(posteriors, dtype=np.float64)
    if p.ndim == 2:
        p = p[None]
    if p.shape[1:] != (5, 5):
        raise ModelError(f"selection criteria need 5x5 posteriors, got {p.shape[1:]}")
    if criterion not in CRITERIA:
        raise ConfigError(f"unknown criterion {criterion!r}; known: {', '.join(CRITERIA)}")
    act = Action.parse(action)
    cols, rows = p.sum(axis=1), p.sum(axis=2)  # marginal of EffectY, of EffectX
    axis = cols if act in (Action.TAP_FROM_RIGHT, Action.TAP_FROM_LEFT) else rows
    low, high = axis[:, 0:2].sum(1), axis[:, 3:5].sum(1)
    wanted_low = act in (Action.TAP_FROM_RIGHT, Action.PUSH)
    if criterion == "strict":
        return low > axis[:, 2:5].sum(1) if wanted_low else high > axis[:, 0:3].sum(1)
    return low > high if wanted_low else high > low


def pair_views(manipulator_views: np.ndarray, object_views: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every (manipulator view, object view) pair as two aligned (n_m * n_o, 12) arrays."""
    n_o = len(object_views)
    return (np.repeat(manipulator_views, n_o, axis=0),
            np.tile(object_views, (len(manipulator_views), 1)))


def _all_object_views(objects: dict[str, np.ndarray]) -> np.ndarray:
    obj = np.concatenate(list(objects.values())) if objects else np.zeros((0, 12))
    if len(obj) == 0:
        raise DatasetError("no object views to select with")
    return obj


def _selected(network: AffordanceNetwork, views: np.ndarray, obj: np.ndarray,
              action: str | int | Action, criterion: str) -> np.ndarray:
    """(n views, n object views): whether each pair's posterior meets the criterion."""
    h, o = pair_views(views, obj)
    ids = np.full(len(h), Action.parse(action).value)
    return criterion_met(network.posteriors(h, o, ids), action, criterion).reshape(len(views), len(obj))


def selection_scores(
    network: AffordanceNetwork,
    manipulators: dict[str, np.ndarray],
    objects: dict[str, np.ndarray],
    actions: tuple[str, ...] = ACTION_NAMES,
    criterion: str = "strict",
) -> dict[str, dict[str, float]]:
    """{action: {manipulator: fraction of (manipulator view x object view) queries whose
    posterior meets the criterion}}, over every object's views."""
    obj = _all_object_views(objects)
    return {a: {name: float(_selected(network, views, obj, a, criterion).mean())
                for name, views in manipulators.items()} for a in actions}


def view_selection(network: AffordanceNetwork, views: np.ndarray, objects: dict[str, np.ndarray],
                   action: str | int | Action, criterion: str = "strict") -> np.ndarray:
    """Per view of a manipulator (the rows of ``views``), the fraction of its (view x
    object view) queries whose posterior meets the criterion for ``action``: which of a
    tool's views the network selects (selection_scores is their mean)."""
    return _selected(network, views, _all_object_views(objects), action, criterion).mean(axis=1)


def average_posterior(network: AffordanceNetwork, manipulator_views: np.ndarray,
                      object_views: np.ndarray, action: str | int | Action) -> tuple[np.ndarray, float]:
    """The 5x5 posterior averaged over every (manipulator view, object view) pair, and the
    fraction of those pairs whose parent configuration was seen in training."""
    h, o = pair_views(manipulator_views, object_views)
    ids = np.full(len(h), Action.parse(action).value)
    return network.posteriors(h, o, ids).mean(axis=0), float(network.seen(h, o, ids).mean())


def bin_labels(edges: tuple[float, ...] = EFFECT_EDGES) -> list[str]:
    """Human labels of the effect bins [m], e.g. ``< -0.06``, ``[-0.06, -0.025)``."""
    labels = [f"< {edges[0]:g}"]
    labels += [f"[{lo:g}, {hi:g})" for lo, hi in zip(edges[:-1], edges[1:], strict=True)]
    return [*labels, f">= {edges[-1]:g}"]


# --- what the shapes add: the action-only baseline --------------------------------------

def effect_bins(effects: np.ndarray, edges: tuple[float, ...] = EFFECT_EDGES) -> np.ndarray:
    """(n, 2) effect bin ids of (dx, dy) [m]; bins are left-closed, as the network's."""
    e = np.asarray(effects, dtype=np.float64).reshape(-1, 2)
    return np.searchsorted(np.asarray(edges, dtype=np.float64), e, side="right").astype(np.int64)


def action_only_accuracy(train: AffordanceRows, test: AffordanceRows,
                         edges: tuple[float, ...] = EFFECT_EDGES) -> Accuracy:
    """Accuracy of predicting, for each action, the most frequent effect bin of the
    training rows on each axis, whatever the shapes: what knowing the action alone gives.
    Scored like ``accuracy`` (ties of the most frequent bins by their expected credit; an
    action without training rows predicts nothing, 1/bins per axis)."""
    if len(test) == 0:
        raise DatasetError("no test rows")
    n_bins = len(edges) + 1
    train_bins, test_bins = effect_bins(train.effects, edges), effect_bins(test.effects, edges)
    credit = []
    for axis in (0, 1):
        counts = np.zeros((max(int(train.actions.max(initial=0)),
                               int(test.actions.max(initial=0))) + 1, n_bins))
        np.add.at(counts, (train.actions, train_bins[:, axis]), 1.0)
        credit.append(_argmax_credit(counts[test.actions], test_bins[:, axis]))
    x, y = credit
    return Accuracy(len(test), float(x.mean()), float(y.mean()), float((x * y).mean()),
                    float(np.isin(test.actions, train.actions, invert=True).mean()))


# --- ground truth: what the trials did ----------------------------------------------------

def _succeeded(action: Action, bins: np.ndarray) -> np.ndarray:
    """Whether effect bins (n, 2) lie in the two bins on the action's side (the strict
    criterion's): draw x in the top two, push x in the bottom two, tapFromRight y in the
    bottom two, tapFromLeft y in the top two."""
    axis = 1 if action in (Action.TAP_FROM_RIGHT, Action.TAP_FROM_LEFT) else 0
    low = action in (Action.TAP_FROM_RIGHT, Action.PUSH)
    return bins[:, axis] <= 1 if low else bins[:, axis] >= 3


def _vocabulary_order(names: set[str]) -> list[str]:
    return [m for m in MANIPULATORS if m in names] + sorted(names - set(MANIPULATORS))


def measured_success_counts(trials: pa.Table, edges: tuple[float, ...] = EFFECT_EDGES
                            ) -> dict[str, dict[str, tuple[int, int]]]:
    """{action: {manipulator: (successes, ok trials)}}: how many ok trials moved the
    object into the strict criterion's bins in the action's direction (with the paper's
    edges: draw dx >= +0.025 m, push dx < -0.025, tapFromRight dy < -0.025, tapFromLeft
    dy >= +0.025). Actions and manipulators in vocabulary order (others after them)."""
    if len(edges) != 4:
        raise ConfigError(f"measured success needs the 5 effect bins of 4 edges, got {len(edges)} edges")
    ok = ok_trials(trials)
    actions = np.asarray(ok.column("action").to_pylist(), dtype=object)
    manipulators = np.asarray(ok.column("manipulator").to_pylist(), dtype=object)
    bins = effect_bins(np.column_stack([ok.column("dx").to_numpy(zero_copy_only=False),
                                        ok.column("dy").to_numpy(zero_copy_only=False)]), edges)
    out: dict[str, dict[str, tuple[int, int]]] = {}
    for a in ACTION_NAMES:
        rows = actions == a
        if not rows.any():
            continue
        hit = _succeeded(Action.parse(a), bins)
        out[a] = {m: (int((hit & rows & (manipulators == m)).sum()),
                      int((rows & (manipulators == m)).sum()))
                  for m in _vocabulary_order(set(manipulators[rows]))}
    return out


def measured_success(trials: pa.Table, edges: tuple[float, ...] = EFFECT_EDGES
                     ) -> dict[str, dict[str, float]]:
    """{action: {manipulator: fraction of its ok trials that succeeded}}
    (see measured_success_counts)."""
    return {a: {m: s / n for m, (s, n) in by.items()}
            for a, by in measured_success_counts(trials, edges).items()}


# --- the tool benchmark: selection scores graded against measured success -----------------

#: A tool succeeds at an action when at least this fraction of its ok trials did.
SUCCESS_THRESHOLD = 0.5
#: How many of the best-scored tools the top-k precision looks at.
TOP_K = 5


@dataclass(frozen=True)
class BenchmarkSummary:
    """How well selection scores tell the tools that succeed from the others."""

    auc: float | None
    spearman: float | None
    top5_precision: float | None
    tools_scored: int
    tools_succeeding: int
    top5: list[str]

    def to_json(self) -> dict:
        return asdict(self)


def benchmark_summary(scores: dict[str, float], success: dict[str, float],
                      threshold: float = SUCCESS_THRESHOLD, top: int = TOP_K
                      ) -> BenchmarkSummary:
    """How well selection scores tell the tools that succeed from the others, over the
    tools that have both a score and a measured success:

    - ``auc``: ROC AUC of the score for "measured success >= threshold" (scikit-learn's
      roc_auc_score; None when all tools are on one side);
    - ``spearman``: Spearman's rank correlation of score and success (scipy; None when
      either is constant);
    - ``top5_precision``: the share of succeeding tools among the ``top`` best scored
      (ties broken by name).
    """
    from scipy.stats import spearmanr
    from sklearn.metrics import roc_auc_score

    names = sorted(set(scores) & set(success))
    s = np.array([scores[n] for n in names], dtype=float)
    y = np.array([success[n] for n in names], dtype=float)
    good = y >= threshold
    auc = float(roc_auc_score(good, s)) if 0 < good.sum() < len(names) else None
    rho = None
    if len(names) >= 3 and np.ptp(s) > 0 and np.ptp(y) > 0:
        rho = float(spearmanr(s, y).statistic)
    ranked = sorted(names, key=lambda n: (-scores[n], n))[:top]
    return BenchmarkSummary(
        auc, rho, float(np.mean([success[n] >= threshold for n in ranked])) if ranked else None,
        len(names), int(good.sum()), ranked)
