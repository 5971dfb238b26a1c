"""What limits the transfer from a simulated run to the real robot's: the effects or the views.

Swaps the views of the two runs to separate the two things a sim-to-real transfer rests on:

- SIM's trials with REAL's views: the simulated effects, as if our silhouettes were the
  robot's. If this reaches the real-hand-trained figure, the effects are good enough
  and the descriptors are what limits the transfer.
- REAL's trials with SIM's views: the robot's own effects, seen through our silhouettes.

Prints, for each (and for SIM as it is and the real-hand-trained reference), the
accuracy per axis of the hand-trained network on REAL's tool rows beside its action-only
baseline, and the draw selection on REAL's tools.
Run: ``python studies/transfer_views.py SIM_RUN REAL_RUN`` (REAL_RUN: an
``icub-aff-sim import-published`` of the published dataset). Writes nothing into either
run (scratch copies). About 10 s on the paper run; findings: docs/studies/.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

from _runs import scratch_copy, sim_and_real
from icub_aff_sim.learning.transfer import transfer_runs


def _line(name: str, r: dict) -> str:
    acc, base = r["accuracy"]["hand_tool"], r["baseline_action_only"]["hand_tool"]
    draw = r["selection"]["hand_tool"]["draw"]
    order = " ".join(f"{t} {draw[t]:.2f}" for t in ("stick", "hook", "rake") if t in draw)
    return (f"{name:<34} hand->tool {100 * acc:5.1f}% (action-only {100 * base:5.1f}%, "
            f"gain {100 * (acc - base):+5.1f}); draw selection {order}")


def main() -> None:
    args = sim_and_real(__doc__)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        a = scratch_copy(args.sim, tmp, "transfer-*", "real")
        as_is = transfer_runs(a, args.real).to_json()
        print(_line("sim trials, sim views (as is)", as_is))
        ref = dict(as_is, accuracy=as_is["reference"],
                   baseline_action_only=as_is["reference_baseline_action_only"],
                   selection=as_is["reference_selection"])
        print(_line("real trials, real views (reference)", ref))
        for name, trials, views in (("sim trials, real views", args.sim, args.real),
                                    ("real trials, sim views", args.real, args.sim)):
            run = tmp / name.replace(" ", "_").replace(",", "")
            shutil.copytree(Path(trials) / "trials", run / "trials")
            shutil.copytree(Path(views) / "views", run / "views")
            print(_line(name, transfer_runs(run, args.real).to_json()))


if __name__ == "__main__":
    main()
