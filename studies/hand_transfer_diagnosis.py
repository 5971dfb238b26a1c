"""Where the real robot's tool views fall in a sim-hand-trained network, and why.

For the hand-trained networks of a simulated run (SIM) and of the real robot's run
(REAL), both as ``transfer`` trains them (SIM's on its simulated hand rows, REAL's on the
robot's), prints:

- each network's accuracy on REAL's tool rows and its draw selection of REAL's tools;
- the cells of the hand views each network was trained on (numbered as the network
  numbers them), the cells where it predicts a draw, and per tool every view's
  manipulator components and cell (the median split of each component) and per cell
  the accuracy the network would give that tool's rows if its views fell there (the
  network as it is): so which cells the views should fall in, and the best they give;
- per tool, each descriptor's mean weighted z-score in the first component (the hands'
  z-score and PCA loading of that descriptor): what puts a view on the straight hand's
  side or the curled hands'. The first component's sign is turned so that the straight
  hand's views are positive.

The network's fitted arrays are read as they are saved (``AffordanceNetwork.to_dict``).
Writes nothing into SIM (a copy is made). Run:
``python studies/hand_transfer_diagnosis.py SIM_RUN REAL_RUN`` (REAL_RUN: an
``icub-aff-sim import-published`` of the published dataset). About 3 s on the paper run
(``make reproduce``) and the imported real run; findings: docs/studies/.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from _runs import scratch_copy, sim_and_real
from icub_aff_sim.core.names import NETWORK_DESCRIPTORS, TOOLS, Action
from icub_aff_sim.learning.expansion import shape_views
from icub_aff_sim.learning.metrics import criterion_met
from icub_aff_sim.learning.network import N_FEATURES, AffordanceNetwork
from icub_aff_sim.learning.rows import learning_data, object_views
from icub_aff_sim.learning.transfer import run_name, transfer_runs


def _cells(net: AffordanceNetwork, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    comps = net.components(h, np.zeros_like(h))[:, : net.n_components]
    codes = net.evidence(h, np.zeros_like(h), np.full(len(h), net.actions[0]))[:, 1 : 1 + net.n_components]
    return comps, np.ravel_multi_index(tuple(codes.T), (net.component_bins,) * net.n_components)


def _contributions(net: AffordanceNetwork, h: np.ndarray, sign: float) -> np.ndarray:
    """(n, 12) each descriptor's term of the first component: loading x (z-score - PCA mean)."""
    d = net.to_dict()
    mean, std = np.asarray(d["zscore"]["mean"][:N_FEATURES]), np.asarray(d["zscore"]["std"][:N_FEATURES])
    pca = d["pca"]["manipulator"]
    z = (h - mean) / std - np.asarray(pca["mean"])
    return sign * z * np.asarray(pca["components"])[0]


def argmax_credit(p: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Per row, 1 where the true bin is the argmax of ``p``, 1/k where it is one of k tied
    maxima: the credit ``metrics.accuracy`` gives a row (ties scored by their expected credit)."""
    top = p == p.max(axis=1, keepdims=True)
    return top[np.arange(len(p)), truth] / top.sum(axis=1)


def _cell_accuracy(net: AffordanceNetwork, rows, n_cells: int) -> np.ndarray:
    """Accuracy per axis of ``rows`` if every row's manipulator cell were each cell."""
    h, o, a, e = rows.arrays()
    ev = net.evidence(h, o, a)
    k = net.n_components
    truth = net.effect_bins(e)
    cpd = np.asarray(net.to_dict()["cpds"]["EffectX"]), np.asarray(net.to_dict()["cpds"]["EffectY"])
    shape = net.parent_shape
    out = np.zeros(n_cells)
    for cell in range(n_cells):
        codes = np.array(np.unravel_index(cell, (net.component_bins,) * k))
        parents = np.column_stack([ev[:, 0], np.tile(codes, (len(ev), 1)), ev[:, 1 + k :]])
        flat = np.ravel_multi_index(tuple(parents.T), shape)
        out[cell] = np.mean([argmax_credit(c[flat], truth[:, i]).mean() for i, c in enumerate(cpd)])
    return out


def _report(label: str, net: AffordanceNetwork, sim_hands: dict, real) -> None:
    n_cells = net.component_bins**net.n_components
    straight = _cells(net, sim_hands["straight"])[0][:, 0]
    sign = 1.0 if np.median(straight) > 0 else -1.0
    objects = np.concatenate(list(object_views(real.views, "tool").values()))
    draws = []
    for cell in range(n_cells):  # a cell draws when most of its (cell, object) queries do
        h = sim_hands["straight"][:1].repeat(len(objects), 0)
        codes = net.evidence(h, objects, np.full(len(objects), Action.DRAW.value))
        cfg = codes.copy()
        cfg[:, 1 : 1 + net.n_components] = np.unravel_index(cell, (net.component_bins,) * net.n_components)
        flat = np.ravel_multi_index(tuple(cfg.T), net.parent_shape)
        d = net.to_dict()["cpds"]
        post = np.asarray(d["EffectX"])[flat][:, :, None] * np.asarray(d["EffectY"])[flat][:, None, :]
        draws.append(float(criterion_met(post, "draw").mean()))
    print(f"\n== {label}: first component turned so that the straight hand is positive; "
          f"draw per cell (share of object views) {' '.join(f'{c}:{x:.2f}' for c, x in enumerate(draws))}")
    for p, v in sim_hands.items():
        _, cells = _cells(net, v)
        print(f"  trained on {p:<8} views: cells {np.bincount(cells, minlength=n_cells).tolist()}")
    for tool in TOOLS:
        rows = real.tool.subset(np.flatnonzero(real.tool.manipulator == tool))
        h = shape_views(real.views, tool)[1]
        comps, cells = _cells(net, h)
        acc = _cell_accuracy(net, rows, n_cells)
        print(f"  real {tool}: cells {np.bincount(cells, minlength=n_cells).tolist()}, accuracy if "
              f"its rows fell in each cell {' '.join(f'{100 * x:.0f}' for x in acc)}%")
        print("    views (component 1, 2; cell): " + "  ".join(
            f"{sign * c[0]:+.1f},{c[1]:+.1f};{k}" for c, k in zip(comps, cells, strict=True)))
        contrib = _contributions(net, h, sign).mean(0)
        print("    mean term of component 1: " + " ".join(f"{n} {x:+.1f}" for n, x in zip(NETWORK_DESCRIPTORS, contrib, strict=True)))


def main() -> None:
    args = sim_and_real(__doc__)
    with tempfile.TemporaryDirectory() as tmp:
        a = scratch_copy(args.sim, Path(tmp), "clips", "published")
        r = transfer_runs(a, args.real).to_json()
        for key, acc, sel in (("sim hands", "accuracy", "selection"),
                              ("real hands", "reference", "reference_selection")):
            draw = r[sel]["hand_tool"]["draw"]
            print(f"{key}-trained on the real tools: {100 * r[acc]['hand_tool']:.1f}% per axis; draw "
                  + " ".join(f"{t} {draw[t]:.2f}" for t in TOOLS))
        sim, real = learning_data(a, write_cache=False), learning_data(args.real, write_cache=False)
        for label, run, model in (("sim-hand-trained", sim, "hand_100"),
                                  ("real-hand-trained", real, f"transfer-{run_name(args.real)}-hand_100")):
            path = a / "models" / f"{model}.json"
            if not path.exists():  # the real run's own network, reused by transfer
                path = args.real / "models" / "hand_100.json"
            net = AffordanceNetwork.load(path)
            hands = {p: shape_views(run.views, p)[1] for p in ("straight", "arched", "bent")}
            _report(label, net, hands, real)


if __name__ == "__main__":
    main()
