"""The robot's own tool silhouettes, swapped in for ours, through the tool views' downstream checks.

What those checks would read if our tool views were exactly the real iCub's.

The tool views aim at silhouettes like the robot's (means within one published sd) and,
on the same run, a hand-trained (HT) network whose strict draw selection of each tool is
within 0.25 of the simulator's measured draw success, with its accuracy on the tool rows
above the action-only baseline. This study swaps the robot's published views in for
ours (an oracle: the best any rendering could do at matching them) and prints, for each
learning seed:

- SIM as it is (our views);
- SIM's trials with the robot's tool views (stick, rake, hook), our hands and objects;
- SIM's trials with the robot's tool and object views;
- the real run itself (the robot's trials and views).

Each line: the HT strict draw selection of each tool / the run's measured draw success
(and the gap), and the HT accuracy on the tool rows against the action-only baseline.
Then, per view of the stick (the robot's and ours), the share of (view x object view)
queries the HT network selects for draw, with the view's squareness, eccentricity and
third-order moment along its length (the wedge's side).

The first two lines, averaged over learning seeds, are the product's yardstick of the
tool views: ``icub-aff-sim fidelity SIM_RUN --against-views REAL_RUN`` (docs/real-data.md).

Run: ``python studies/oracle_views.py SIM_RUN REAL_RUN [--seeds N]`` (REAL_RUN: an
``icub-aff-sim import-published`` of the published dataset). Writes nothing in either run.
About 7 s at 3 seeds on the paper run; findings: docs/calibration/ and docs/studies/.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from _runs import mixed_views_run, run_study
from icub_aff_sim.core.names import NETWORK_DESCRIPTORS
from icub_aff_sim.learning.cache import trained_network
from icub_aff_sim.learning.expansion import shape_views
from icub_aff_sim.learning.experiments import evaluate_run
from icub_aff_sim.learning.metrics import view_selection
from icub_aff_sim.learning.rows import learning_data, load_views, object_views
from icub_aff_sim.learning.settings import resolve_settings

TOOLS = ("stick", "hook", "rake")
OBJECTS = ("pear", "ylego")
#: the aim: the HT draw selection within this of the measured draw success
TOLERANCE = 0.25


def _line(name: str, m: dict) -> str:
    sel, ok = m["selection"]["hand_tool"]["draw"], m["measured_success"]["draw"]
    gaps = {t: abs(sel[t] - ok[t]) for t in TOOLS}
    tools = "  ".join(f"{t} {sel[t]:.2f}/{ok[t]:.2f}{'' if gaps[t] <= TOLERANCE else ' MISS'}"
                      for t in TOOLS)
    acc, base = m["accuracy"]["hand_tool"], m["baseline_action_only"]["hand_tool"]
    return (f"  {name:<34} HT draw / measured: {tools};  HT on tools {100 * acc:5.1f}% "
            f"(action-only {100 * base:5.1f}%{'' if acc > base else ', NOT above'})")


def _per_view(run: Path, seed: int, who: str) -> None:
    """The HT network's draw selection of each stick view of ``run``."""
    cfg = resolve_settings(run, seed=seed).config
    data = learning_data(run, cfg, write_cache=False)
    net = trained_network(run, "hand_100", data.hand, cfg.network_args())
    views = load_views(run)
    table = shape_views(views, "stick")[1]
    objects = object_views(views, "tool")
    per = view_selection(net, table, objects, "draw")
    print(f"  {who}: {int((per >= 0.5).sum())} of {len(per)} stick views selected "
          "for draw by most object views")
    col = NETWORK_DESCRIPTORS.index
    for i, share in enumerate(per):
        row = table[i]
        along = row[col("nu30")] if row[col("nu20")] > row[col("nu02")] else row[col("nu03")]
        print(f"    view {i:2d}: draw {share:.2f}   squareness {row[col('squareness')]:.2f}  "
              f"eccentricity {row[col('eccentricity')]:.2f}  third moment along it {along:+.3f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sim", type=Path, help="a simulated run (make reproduce)")
    parser.add_argument("real", type=Path, help="the imported real run (import-published)")
    parser.add_argument("--seeds", type=int, default=3, help="learning seeds 0..N-1 (default 3)")
    args = parser.parse_args()
    if args.seeds < 1:
        parser.error(f"--seeds must be at least 1, got {args.seeds}")
    with tempfile.TemporaryDirectory() as tmp:
        runs = {
            "our views (as is)": mixed_views_run(Path(tmp) / "as-is", args.sim, {}),
            "robot's tool views": mixed_views_run(Path(tmp) / "tools", args.sim,
                                                  dict.fromkeys(TOOLS, args.real)),
            "robot's tool and object views": mixed_views_run(
                Path(tmp) / "tools-objects", args.sim, dict.fromkeys(TOOLS + OBJECTS, args.real)),
            "the robot (its trials and views)": mixed_views_run(Path(tmp) / "real", args.real, {}),
        }
        for seed in range(args.seeds):
            print(f"learning seed {seed}:")
            for name, run in runs.items():
                print(_line(name, evaluate_run(run, seed=seed).to_json()))
        print("stick views, HT network of learning seed 0 on SIM's trials:")
        _per_view(runs["robot's tool views"], 0, "the robot's")
        _per_view(runs["our views (as is)"], 0, "ours")


if __name__ == "__main__":
    run_study(main, "oracle_views.py")
