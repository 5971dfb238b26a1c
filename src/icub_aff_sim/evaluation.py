"""Pure metrics of the affordance network, as the 2017 paper measured it (REFERENCE section 7).

Effect prediction accuracy, the action-only baseline (what knowing the action alone
predicts), tool selection with the strict ("two vs three") and generous ("two vs two")
criteria, view-averaged queries, and the measured success of trials (the ground truth
beside a selection). Takes arrays, tables and networks; reads and writes no files (the
run-level stage is learning.py, golden files regression.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from .dataset import AFFORDANCE_H_COLUMNS, AFFORDANCE_O_COLUMNS
from .errors import ConfigError, DatasetError, ModelError
from .network import EFFECT_EDGES, AffordanceNetwork
from .vocabulary import ACTION_NAMES, Action

EXPERIMENTS: tuple[str, ...] = ("hand_hand", "tool_tool", "hand_tool")
SELECTIONS: tuple[str, ...] = ("hand_tool", "tool_tool", "hand_hand")
CRITERIA: tuple[str, ...] = ("strict", "generous")
#: Published accuracies (REFERENCE section 7), per axis averaged.
PAPER_ACCURACY: dict[str, float] = {"hand_hand": 0.72, "tool_tool": 0.58, "hand_tool": 0.53}
_ONE = {"stick": 1.0, "hook": 1.0, "rake": 1.0}
#: Published tool selection, strict criterion: HT = trained on hands, TT = on tools.
PAPER_SELECTION: dict[str, dict[str, dict[str, float]]] = {
    "hand_tool": {"tapFromRight": dict(_ONE), "tapFromLeft": dict(_ONE),
                  "draw": {"stick": 0.54, "hook": 0.62, "rake": 1.0}, "push": dict(_ONE)},
    "tool_tool": {"tapFromRight": dict(_ONE), "tapFromLeft": dict(_ONE),
                  "draw": {"stick": 0.15, "hook": 0.15, "rake": 0.46}, "push": dict(_ONE)},
}



# --- rows --------------------------------------------------------------------------

@dataclass(frozen=True)
class AffordanceRows:
    """Expanded rows as arrays: features (n, 12) each, action ids (n,), effects (n, 2) [m]."""

    manipulator_features: np.ndarray
    object_features: np.ndarray
    actions: np.ndarray
    effects: np.ndarray
    manipulator: np.ndarray
    object: np.ndarray

    @classmethod
    def from_table(cls, table: pa.Table) -> AffordanceRows:
        def matrix(cols):
            return np.column_stack([table.column(c).to_numpy(zero_copy_only=False)
                                    for c in cols]).astype(np.float64)

        labels = {a.label: a.value for a in Action}
        actions = np.asarray([labels[a] for a in table.column("action").to_pylist()], np.int64)
        return cls(
            matrix(AFFORDANCE_H_COLUMNS), matrix(AFFORDANCE_O_COLUMNS), actions,
            matrix(("dx", "dy")),
            np.asarray(table.column("manipulator").to_pylist(), dtype=object),
            np.asarray(table.column("object").to_pylist(), dtype=object),
        )

    def __len__(self) -> int:
        return len(self.actions)

    def subset(self, index: np.ndarray) -> AffordanceRows:
        return AffordanceRows(self.manipulator_features[index], self.object_features[index],
                              self.actions[index], self.effects[index],
                              self.manipulator[index], self.object[index])

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return self.manipulator_features, self.object_features, self.actions, self.effects


def split(n: int, train_fraction: float = 0.8, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A seeded random split of n rows: (train indices, test indices)."""
    if not 0.0 < train_fraction < 1.0:
        raise ConfigError(f"train fraction must be within (0, 1), got {train_fraction}")
    perm = np.random.default_rng(seed).permutation(n)
    k = int(math.floor(n * train_fraction))
    return np.sort(perm[:k]), np.sort(perm[k:])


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


def selection_scores(
    network: AffordanceNetwork,
    manipulators: dict[str, np.ndarray],
    objects: dict[str, np.ndarray],
    actions: tuple[str, ...] = ACTION_NAMES,
    criterion: str = "strict",
) -> dict[str, dict[str, float]]:
    """{action: {manipulator: fraction of (manipulator view x object view) queries whose
    posterior meets the criterion}}, over every object's views."""
    obj = np.concatenate(list(objects.values())) if objects else np.zeros((0, 12))
    if len(obj) == 0:
        raise DatasetError("no object views to select with")
    out: dict[str, dict[str, float]] = {a: {} for a in actions}
    for name, views in manipulators.items():
        h, o = pair_views(views, obj)
        for a in actions:
            ids = np.full(len(h), Action.parse(a).value)
            met = criterion_met(network.posteriors(h, o, ids), a, criterion)
            out[a][name] = float(met.mean())
    return out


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

