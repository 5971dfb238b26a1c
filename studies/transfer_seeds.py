"""How much of the sim-to-real transfer figure is the seeds: the sim-hand-trained network on
the real robot's tool trials, over learning seeds and campaign seeds, beside the
real-hand-trained network on the same rows at the same learning seed.

The learning seed draws the paper's uniform noise on each hand effect of each expanded row
(``[learning] seed``, ``transfer --seed``); the campaign seed (``[experiment] seed``) draws
the trials' noise and the objects' views. The real robot's ~245 hand trials make its own
network move with the learning seed; each simulated run is one campaign seed. Prints, per
simulated run and learning seed, the accuracy per axis on the real tools of the
sim-hand-trained network, its action-only baseline and the real-hand-trained reference,
then their means and spreads, and in how many (run, seed) pairs the sim network reaches
the reference of the same seed.

Run: ``python studies/transfer_seeds.py REAL_RUN SIM_RUN [SIM_RUN ...] [--seeds N]``
(REAL_RUN: an ``icub-aff-sim import-published`` of the published dataset; SIM_RUN:
``reproduce`` runs of the paper config, one per campaign seed). Writes nothing into the
runs (each is copied first). About 10 s per simulated run at 5 seeds (43 s for 4 runs);
findings: docs/studies/.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from _runs import scratch_copy
from icub_aff_sim.learning.transfer import transfer_runs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("real", type=Path, help="the imported real run (import-published)")
    parser.add_argument("sims", type=Path, nargs="+", help="simulated runs (reproduce), one per campaign seed")
    parser.add_argument("--seeds", type=int, default=5, help="learning seeds 0..N-1 (default 5, at least 2)")
    args = parser.parse_args()
    if args.seeds < 2:
        parser.error(f"--seeds must be at least 2 (a spread needs two), got {args.seeds}")
    for path in (args.real, *args.sims):
        if not path.is_dir():
            parser.error(f"{path} is not a run directory")
    sim_acc, ref_acc = np.zeros((len(args.sims), args.seeds)), np.zeros(args.seeds)
    base_acc = np.zeros_like(sim_acc)
    print(f"{'simulated run':<28} seed  sim hand->real tool  action-only  real hand->real tool")
    for i, run in enumerate(args.sims):
        with tempfile.TemporaryDirectory() as tmp:
            copy = scratch_copy(run, Path(tmp), "clips", "published")
            for s in range(args.seeds):
                r = transfer_runs(copy, args.real, seed=s).to_json()
                sim_acc[i, s] = r["accuracy"]["hand_tool"]
                base_acc[i, s] = r["baseline_action_only"]["hand_tool"]
                ref_acc[s] = r["reference"]["hand_tool"]
                print(f"{run.name:<28} {s:>4}  {100 * sim_acc[i, s]:>18.1f}%  {100 * base_acc[i, s]:>10.1f}%  "
                      f"{100 * ref_acc[s]:>19.1f}%")
    print(f"\nreal-hand-trained over {args.seeds} learning seeds: {100 * ref_acc.mean():.1f}% "
          f"(sd {100 * ref_acc.std(ddof=1):.1f}, {100 * ref_acc.min():.1f}-{100 * ref_acc.max():.1f})")
    for i, run in enumerate(args.sims):
        print(f"sim-hand-trained, {run.name}: {100 * sim_acc[i].mean():.1f}% "
              f"(sd {100 * sim_acc[i].std(ddof=1):.1f}, {100 * sim_acc[i].min():.1f}-{100 * sim_acc[i].max():.1f})")
    print(f"sim-hand-trained, all {sim_acc.size} (run, seed) pairs: {100 * sim_acc.mean():.1f}% "
          f"(sd {100 * sim_acc.std(ddof=1):.1f}); its action-only baseline {100 * base_acc.mean():.1f}%")
    reach = int((sim_acc >= ref_acc[None, :]).sum())
    print(f"the sim network reaches the real-hand-trained one of the same learning seed in {reach} "
          f"of {sim_acc.size} pairs; beats its own action-only baseline in {int((sim_acc > base_acc).sum())}")


if __name__ == "__main__":
    main()
