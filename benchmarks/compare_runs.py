"""Are two runs of the same experiment the same? Tool models, trial rows, tool benchmark.

Run: ``python benchmarks/compare_runs.py RUN_A RUN_B``. Compares, byte for byte, the
generated tools (RUN/assets/tools: every model and family.csv); the trial rows of every
trial id both runs hold (a run of a smaller config with the same seed and family holds a
subset of the same ids and seeds); and, when both have one, metrics.json's
``tool_benchmark``. Prints what differs and exits 1 if anything does.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from icub_aff_sim.storage.tables import read_trials


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.glob("*")) if p.is_file()}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a", type=Path)
    parser.add_argument("b", type=Path)
    args = parser.parse_args()
    problems = []

    ta, tb = _files(args.a / "assets" / "tools"), _files(args.b / "assets" / "tools")
    differ = sorted(n for n in set(ta) & set(tb) if ta[n] != tb[n])
    print(f"tool models: {len(ta)} and {len(tb)} files, {len(set(ta) & set(tb))} in both, "
          f"{len(differ)} differ")
    if differ or set(ta) != set(tb):
        problems.append(f"tool files differ: {differ or sorted(set(ta) ^ set(tb))}")

    ra = {r["trial_id"]: r for r in read_trials(args.a).to_pylist()}
    rb = {r["trial_id"]: r for r in read_trials(args.b).to_pylist()}
    both = sorted(set(ra) & set(rb))
    def same(x: dict, y: dict) -> bool:  # NaN (a trial that measured nothing) equals NaN
        return x.keys() == y.keys() and all(
            x[k] == y[k] or (isinstance(x[k], float) and x[k] != x[k] and y[k] != y[k]) for k in x)

    # sim_time and everything else the trial measured; nothing of the host
    bad = [t for t in both if not same(ra[t], rb[t])]
    print(f"trials: {len(ra)} and {len(rb)}, {len(both)} ids in both, {len(bad)} rows differ")
    if bad:
        problems.append(f"trial rows differ: {bad[:5]}")

    ma, mb = (args.a / "report" / "metrics.json"), (args.b / "report" / "metrics.json")
    if ma.exists() and mb.exists():
        ba = json.loads(ma.read_text()).get("tool_benchmark")
        bb = json.loads(mb.read_text()).get("tool_benchmark")
        if ba is not None and bb is not None:
            same = ba == bb
            print(f"tool benchmark: {'identical' if same else 'differs'}")
            if not same:
                problems.append("tool benchmark differs")
    for p in problems:
        print(f"DIFFERENT: {p}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
