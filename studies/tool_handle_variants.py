"""The 2016 tools' handle in their silhouettes: which choice moves which descriptor, and the yardstick.

The tools are held by a large cream handle (models/props.py GRIP_RADIUS, GRIP_FRONT;
assets/tools/README.md), which a brightness segmentation of the robot's camera image
kept with the shaft. For each way of seeing it (``silhouette.TOOL_HANDLE_IN_MASK``:
"none", the shaft and head alone; "occluded", the handle where the fist does not hide
it; "whole", the handle with the fingers over it) and each share of views over the table
(``view_plan.TOOL_OVER_TABLE_SHARE``), this renders the published views of the stick,
rake and hook at imagination seeds 0 and 2017 and prints the five descriptor means per
tool (count within one published sd, of 15), then on SIM_RUN's trials (its views, with
these tool views rendered at SIM_RUN's seed swapped in) the yardstick of
``icub-aff-sim fidelity --against-views``: the hand-trained draw selection of each tool
with these views beside that with the robot's, and the accuracies.

Run: ``python studies/tool_handle_variants.py SIM_RUN REAL_RUN [--variants none,whole]
[--shares 0.6]`` (REAL_RUN: an ``icub-aff-sim import-published``). Writes nothing in
either run; about 20 s per variant. Findings: docs/calibration/tools.md.
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

from _runs import run_study  # noqa: E402
from icub_aff_sim.analysis.fidelity import (  # noqa: E402
    SHAPE_DESCRIPTORS,
    published_descriptors,
    view_fidelity,
)
from icub_aff_sim.config import load_config  # noqa: E402
from icub_aff_sim.learning.rows import load_views  # noqa: E402
from icub_aff_sim.learning.view_swap import swap_views, view_yardstick  # noqa: E402
from icub_aff_sim.pipeline.imagine import imagine  # noqa: E402
from icub_aff_sim.storage.rundir import RunDir  # noqa: E402
from icub_aff_sim.storage.schema import views_table  # noqa: E402
from icub_aff_sim.storage.tables import write_views  # noqa: E402
from icub_aff_sim.vision import silhouette, view_plan  # noqa: E402

TOOLS = ("stick", "rake", "hook")
SEEDS = (0, 2017)  # imagine's default, and the paper's


def _views(seed: int):
    result = imagine(list(TOOLS), seed=seed, progress=False)
    rows = [{"shape": v.shape, "view": v.view, **v.descriptors} for v in result.views
            if v.descriptors is not None]
    failed = sum(v.descriptors is None for v in result.views)
    return views_table(rows), failed


def _means(table) -> tuple[int, str]:
    rows = [r for r in view_fidelity(table) if r.shape in TOOLS]
    by_tool = {t: [r for r in rows if r.shape == t] for t in TOOLS}
    text = "; ".join(f"{t} {sum(r.within for r in rs)}/5 ("
                     + " ".join(f"{r.descriptor[:4]} {r.mean:.2f}" for r in rs) + ")"
                     for t, rs in by_tool.items())
    return sum(r.within for r in rows), text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sim", type=Path, help="a simulated run of the paper's config")
    parser.add_argument("real", type=Path, help="the imported real run (import-published)")
    parser.add_argument("--variants", default="none,occluded,whole",
                        help=f"comma-separated, of {', '.join(silhouette.TOOL_HANDLE_CHOICES)}")
    parser.add_argument("--shares", default=str(view_plan.TOOL_OVER_TABLE_SHARE),
                        help="comma-separated shares of the tool views over the table")
    parser.add_argument("--seeds", type=int, default=5, help="learning seeds 0..N-1 (default 5)")
    args = parser.parse_args()
    variants = args.variants.split(",")
    bad = [v for v in variants if v not in silhouette.TOOL_HANDLE_CHOICES]
    if bad:
        parser.error(f"unknown variants {bad}; known: {', '.join(silhouette.TOOL_HANDLE_CHOICES)}")
    shares = [float(s) for s in args.shares.split(",")]
    real = published_descriptors()
    print("published: " + "; ".join(
        f"{t} " + " ".join(f"{d[:4]} {real[(t, d)].mean:.2f}+-{real[(t, d)].sd:.2f}"
                           for d in SHAPE_DESCRIPTORS) for t in TOOLS))
    own = load_views(args.sim)
    run_seed = load_config(RunDir(args.sim).config_path).seed  # the seed its views were rendered at
    for variant in variants:
        for share in shares:
            silhouette.TOOL_HANDLE_IN_MASK = variant
            view_plan.TOOL_OVER_TABLE_SHARE = share
            counts, tables = [], {}
            for seed in dict.fromkeys((*SEEDS, run_seed)):
                tables[seed], failed = _views(seed)
                n, text = _means(tables[seed])
                counts.append(n)
                print(f"{variant:>8} share {share:.2f} seed {seed:4d}: {n:2d} of 15 within 1 sd, "
                      f"{failed} views failed; {text}")
            with tempfile.TemporaryDirectory() as tmp:
                copy = Path(tmp) / "sim"
                shutil.copytree(args.sim, copy, ignore=shutil.ignore_patterns(
                    "views", "models", "affordances*", "report", "published", "real", "clips"))
                write_views(swap_views(own, tables[run_seed], TOOLS), RunDir(copy).views_dir)
                y = view_yardstick(copy, args.real, seeds=range(args.seeds))
            draws = ", ".join(f"{t} {y.selection['ours']['draw'][t]:.2f}/"
                              f"{y.selection['robot_views']['draw'][t]:.2f}" for t in TOOLS)
            acc = y.accuracy_hand_tool
            print(f"{variant:>8} share {share:.2f}: {counts[0]} / {counts[1]} of 15 (seeds "
                  f"{', '.join(map(str, SEEDS))}); HT draw ours/robot's "
                  f"{draws}; HT on tools {100 * acc['ours']:.1f}% / {100 * acc['robot_views']:.1f}% "
                  f"({'within' if y.within else 'outside'} the yardstick)", flush=True)


if __name__ == "__main__":
    run_study(main, "tool_handle_variants.py")
