"""How much of the robot's per-cell spread is one trial: the spread ratio with each cell's extreme left out.

`icub-aff-sim fidelity` compares each cell's simulated sd with the robot's (the median of
sim sd / real sd over a kind's cells and both axes). Ten trials a cell make an sd that
one trial can set: the robot's tool cells hold effects of 30-50 cm in directions the
action does not move objects (a push that carried the brick 35 cm toward the robot and 43
cm to its right). This study prints, per kind of manipulator, the median ratio as
`fidelity` counts it, against the robot's sd with its single most extreme trial per
cell and axis left out (the one farthest from the cell's median), with the same left out
of both, and how many cell-axes lose a third or more of the robot's sd to one trial.

Run: ``python studies/spread_tails.py SIM REAL`` (REAL: an ``icub-aff-sim
import-published`` of the published dataset; a reproduce run with ``--real`` keeps one
in SIM/real). Reads the runs' trials only; under a second. Findings:
docs/studies/accuracy-sources.md.
"""

from __future__ import annotations

import numpy as np

from _runs import KINDS, run_study, sim_and_real
from icub_aff_sim.storage.rundir import as_run
from icub_aff_sim.storage.schema import ok_trials

#: A cell whose effects do not move at all along an axis has no ratio there.
SD_TINY = 1e-9


def cells(rows: list[dict]) -> dict[tuple[str, str, str], dict[str, np.ndarray]]:
    out: dict[tuple, dict[str, list]] = {}
    for r in rows:
        cell = out.setdefault((r["manipulator"], r["object"], r["action"]), {"dx": [], "dy": []})
        cell["dx"].append(r["dx"])
        cell["dy"].append(r["dy"])
    return {k: {a: np.array(v) for a, v in c.items()} for k, c in out.items()}


def without_extreme(values: np.ndarray) -> np.ndarray:
    return np.delete(values, np.argmax(np.abs(values - np.median(values))))


def sd(values: np.ndarray) -> float:
    """The population sd (divided by n), on the footing of fidelity's spread ratio."""
    return max(float(values.std()), SD_TINY)


def main() -> None:
    args = sim_and_real(__doc__)
    sim = cells(ok_trials(as_run(args.sim).require_run().trials()).to_pylist())
    real = cells(ok_trials(as_run(args.real).require_run().trials()).to_pylist())
    for kind, names in KINDS.items():
        plain, real_trimmed, both_trimmed, set_by_one = [], [], [], 0
        for key in sorted(k for k in real if k[0] in names and k in sim):
            for axis in ("dx", "dy"):
                s, r = sim[key][axis], real[key][axis]
                if len(s) < 3 or len(r) < 3:
                    continue
                plain.append(sd(s) / sd(r))
                real_trimmed.append(sd(s) / sd(without_extreme(r)))
                both_trimmed.append(sd(without_extreme(s)) / sd(without_extreme(r)))
                set_by_one += sd(without_extreme(r)) <= sd(r) * 2 / 3
        if not plain:
            print(f"{kind}: no cells in both runs")
            continue
        print(f"{kind}: median spread ratio {np.median(plain):.2f} over {len(plain)} cell-axes; "
              f"against the robot's sd without its most extreme trial {np.median(real_trimmed):.2f}; "
              f"both without theirs {np.median(both_trimmed):.2f}; "
              f"the robot's sd falls by a third or more without one trial in {set_by_one}")


if __name__ == "__main__":
    run_study(main, "spread_tails.py")
