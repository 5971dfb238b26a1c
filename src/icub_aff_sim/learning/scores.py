"""What a trained network scores on test rows, beside the action-only baseline.

The paper's measure, accuracy per axis (docs/reference.md section 7), with both axes at
once and the share of unseen parent configurations, beside what the action alone
predicts from the same training rows; and per action the effect bins the network
predicts beside those observed (what a transfer shows).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..core.names import Action
from .metrics import accuracy, action_only_accuracy
from .network import AffordanceNetwork
from .rows import AffordanceRows


@dataclass(frozen=True)
class BinShares:
    """Per action: the share of test rows predicted in each effect bin (argmax per axis)
    beside the share observed there."""

    rows: int
    predicted_x: list[float]
    observed_x: list[float]
    predicted_y: list[float]
    observed_y: list[float]

    def to_json(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Scores:
    """A network's effect prediction on test rows beside the action-only baseline trained
    on the same rows; ``model``: the network's file; ``bins``: per action, BinShares."""

    train_rows: int
    test_rows: int
    accuracy: float  # per axis, the paper's measure
    accuracy_x: float
    accuracy_y: float
    accuracy_both_axes: float
    unseen_test_rows: float
    baseline_action_only: float
    baseline_action_only_x: float
    baseline_action_only_y: float
    baseline_action_only_both_axes: float
    gain_over_baseline: float
    model: str
    bins: dict[str, BinShares] | None = None

    @classmethod
    def of(cls, net: AffordanceNetwork, train: AffordanceRows, test: AffordanceRows,
           model: str, bins: bool = False) -> Scores:
        """``net`` (trained on ``train``) on ``test``, beside the baseline of ``train``;
        with ``bins``, also the bins per action."""
        acc = accuracy(net, test)
        base = action_only_accuracy(train, test, net.effect_edges)
        return cls(len(train), len(test), acc.per_axis, acc.x, acc.y, acc.both, acc.unseen,
                   base.per_axis, base.x, base.y, base.both, acc.per_axis - base.per_axis,
                   model, bins_by_action(net, test) if bins else None)

    def to_json(self) -> dict:
        out = {k: v for k, v in asdict(self).items() if k != "bins"}
        if self.bins is not None:
            out["bins"] = {a: b.to_json() for a, b in self.bins.items()}
        return out


def _bin_shares(p: np.ndarray) -> np.ndarray:
    """Fraction of rows whose argmax is each bin; k tied maxima share a row by 1/k."""
    top = p == p.max(axis=1, keepdims=True)
    return (top / top.sum(axis=1, keepdims=True)).mean(axis=0)


def bins_by_action(net: AffordanceNetwork, rows: AffordanceRows) -> dict[str, BinShares]:
    """Per action: the share of rows the network predicts in each effect bin (argmax per
    axis) beside the share of rows observed there."""
    h, o, a, e = rows.arrays()
    px, py = net.marginals(h, o, a)
    truth = net.effect_bins(e)
    n = net.n_effect_bins
    out = {}
    for act in Action:
        keep = a == act.value
        if not keep.any():
            continue
        out[act.label] = BinShares(
            int(keep.sum()),
            _bin_shares(px[keep]).tolist(),
            (np.bincount(truth[keep, 0], minlength=n) / keep.sum()).tolist(),
            _bin_shares(py[keep]).tolist(),
            (np.bincount(truth[keep, 1], minlength=n) / keep.sum()).tolist(),
        )
    return out


def figures(table: dict[str, Scores | None], field: str) -> dict[str, float | None]:
    """{name: one figure of each entry's scores (None where the entry is)}."""
    return {n: None if s is None else getattr(s, field) for n, s in table.items()}


__all__ = ["BinShares", "Scores", "bins_by_action", "figures"]
