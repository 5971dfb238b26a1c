"""How well the simulated hand views name the robot's: each real hand view gets the posture of its nearest simulated one.

For each of the real robot's hand views (REAL: an imported run, 15 straight, 15 arched,
13 bent), the nearest of VIEWS' simulated hand views in the 12 descriptors the network
reads (docs/reference.md section 4), each descriptor divided by the real hand views'
pooled sd (the z-scoring of ``icub-aff-sim fidelity --views DIR --real-views REAL`` and of
the hand-trained network before its PCA), names it; the share named by their own
posture, the confusion table, and the same with each posture's mean instead of its
views. For scale, the real views among themselves (each named by its nearest other real
view). VIEWS: an ``imagine`` folder or a run (its views table).

Run: ``python studies/hand_view_naming.py VIEWS REAL``; under a second, writes nothing.
Findings: docs/calibration/hands.md.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from _runs import run_study
from icub_aff_sim.core.errors import IcubAffSimError
from icub_aff_sim.core.names import NETWORK_DESCRIPTORS, POSTURES
from icub_aff_sim.learning.rows import load_views
from icub_aff_sim.storage.schema import read_views


def _hands(table) -> tuple[np.ndarray, np.ndarray]:
    shapes = np.asarray(table.column("shape").to_pylist(), dtype=object)
    x = np.column_stack([np.asarray(table.column(d).to_pylist(), dtype=float) for d in NETWORK_DESCRIPTORS])
    keep = np.isin(shapes, list(POSTURES))
    return shapes[keep], x[keep]


def _views(path: Path):
    table_file = path / "views.parquet"
    return read_views(table_file) if table_file.is_file() else load_views(path)


def _report(title: str, truth: np.ndarray, named: np.ndarray) -> None:
    postures = list(POSTURES)
    right = int((named == truth).sum())
    print(f"{title}: {right} of {len(truth)} named by their own posture ({100 * right / len(truth):.1f}%)")
    print("  real \\ named  " + " ".join(f"{p:>8}" for p in postures))
    for p in postures:
        print(f"  {p:<12} " + " ".join(f"{int(((truth == p) & (named == q)).sum()):8d}" for q in postures))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("views", type=Path, help="an imagine folder or a simulated run")
    parser.add_argument("real", type=Path, help="the imported real run (import-published)")
    args = parser.parse_args()
    real_shapes, real_x = _hands(load_views(args.real))
    sim_shapes, sim_x = _hands(_views(args.views))
    missing = [p for p in POSTURES if p not in set(real_shapes) or p not in set(sim_shapes)]
    if missing:
        raise IcubAffSimError(f"no views of {', '.join(missing)} in both {args.views} and {args.real}")
    sd = real_x.std(axis=0, ddof=1)
    real_z, sim_z = real_x / sd, sim_x / sd
    d = ((real_z[:, None, :] - sim_z[None, :, :]) ** 2).sum(-1)
    _report("nearest simulated view", real_shapes, sim_shapes[d.argmin(1)])
    postures = np.array(list(POSTURES), dtype=object)
    means = np.array([sim_z[sim_shapes == p].mean(0) for p in postures])
    _report("nearest simulated posture mean", real_shapes,
            postures[((real_z[:, None, :] - means[None]) ** 2).sum(-1).argmin(1)])
    own = ((real_z[:, None, :] - real_z[None, :, :]) ** 2).sum(-1)
    np.fill_diagonal(own, np.inf)
    _report("the real views among themselves (nearest other real view)", real_shapes, real_shapes[own.argmin(1)])


if __name__ == "__main__":
    run_study(main, "hand_view_naming.py")
