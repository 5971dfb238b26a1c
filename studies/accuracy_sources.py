"""Where the network's accuracies part from the robot's: the effects or the views, and which cells.

The paper's three experiments (hand/hand, tool/tool, hand/tool) rest on two things a
simulated run supplies, the trials' effects and the shapes' views. This study measures
the accuracy per axis and its action-only baseline on SIM as it is and on scratch runs
that take, for one kind of manipulator at a time, the robot's effects (REAL's trials of
that kind), the robot's views (REAL's views of that kind and of the objects), or both.
With both taken for hands and tools the figures are the real pipeline's, to the digit:
the check that the swaps are all that changes.

Then, with ``--cells``, SIM with the robot's trials in the chosen cells only, to find
which cells carry a gap. A filter is MANIPULATORS:OBJECTS:ACTIONS with comma lists and
shell-style wildcards (``straight,arched,bent:pear:tap*``); ``@dx`` or ``@dy`` after it
swaps that axis alone (each simulated trial takes the robot's value of the trial with
its repetition's index, cycled over the robot's trials of the cell).

Run: ``python studies/accuracy_sources.py SIM REAL [--cells FILTER ...]`` (REAL: an
``icub-aff-sim import-published`` of the published dataset; a reproduce run with
``--real`` keeps one in SIM/real). Writes nothing into either run (scratch copies).
About 3 s an evaluation on the paper run (9 rows and one per filter); findings:
docs/studies/accuracy-sources.md.
"""

from __future__ import annotations

import argparse
import fnmatch
import tempfile
from pathlib import Path

import pyarrow as pa

from _runs import KINDS, run_study, scratch_run
from icub_aff_sim.learning.experiments import evaluate_run
from icub_aff_sim.learning.metrics import EXPERIMENTS
from icub_aff_sim.learning.rows import load_views
from icub_aff_sim.learning.view_swap import swap_views
from icub_aff_sim.storage.rundir import as_run

CELL = ("manipulator", "object", "action")


def parse_filter(text: str) -> tuple[tuple[list[str], list[str], list[str]], str | None]:
    """``M:O:A[@axis]`` as three lists of patterns and the axis (None: whole trials)."""
    spec, at, axis = text.partition("@")
    parts = spec.split(":")
    if len(parts) != 3 or not all(parts) or (at and axis not in ("dx", "dy")):
        raise ValueError(f"bad --cells filter {text!r}: expected "
                         "MANIPULATORS:OBJECTS:ACTIONS[@dx|@dy], e.g. 'stick,rake:*:draw@dy'")
    return tuple(p.split(",") for p in parts), axis or None


def matches(row: dict, patterns) -> bool:
    return all(any(fnmatch.fnmatch(row[key], p) for p in pats)
               for key, pats in zip(CELL, patterns, strict=True))


def swapped_trials(sim: list[dict], real: list[dict], patterns, axis: str | None) -> list[dict]:
    """SIM's rows with the matching cells' trials (or one axis of them) the robot's."""
    if axis is None:
        return ([r for r in sim if not matches(r, patterns)]
                + [dict(r, trial_id=f"real-{r['trial_id']}") for r in real if matches(r, patterns)])
    by_cell: dict[tuple, list[float]] = {}
    for r in real:
        if r["status"] == "ok":
            by_cell.setdefault(tuple(r[k] for k in CELL), []).append(r[axis])
    out = []
    for r in sim:
        values = by_cell.get(tuple(r[k] for k in CELL))
        if values and matches(r, patterns):
            r = dict(r, **{axis: values[r["repetition"] % len(values)]})
        out.append(r)
    return out


def scores(run: Path) -> dict[str, tuple[float | None, float | None]]:
    m = evaluate_run(run)
    return {e: (m.accuracy[e], m.baseline_action_only[e]) for e in EXPERIMENTS}


def line(name: str, s: dict) -> str:
    def pct(v):
        return "  n/a" if v is None else f"{100 * v:5.1f}"
    return f"{name:<44}" + "".join(f" | {pct(a)} {pct(b)}" for a, b in s.values())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sim", type=Path, help="a simulated run (make reproduce)")
    parser.add_argument("real", type=Path, help="the imported real run (import-published)")
    parser.add_argument("--cells", nargs="+", default=[], metavar="FILTER",
                        help="also swap the robot's trials into these cells only, one row each")
    args = parser.parse_args()
    try:
        filters = [(f, *parse_filter(f)) for f in args.cells]
    except ValueError as exc:
        parser.error(str(exc))
    sim_run, real_run = as_run(args.sim).require_run(), as_run(args.real).require_run()
    sim_table = sim_run.trials()
    sim, real = sim_table.to_pylist(), real_run.trials().to_pylist()
    sim_views, real_views = load_views(sim_run), load_views(real_run)

    objects = sorted({r["object"] for r in sim})

    def views_with(kinds) -> pa.Table:
        return swap_views(sim_views, real_views, [s for k in kinds for s in KINDS[k]] + objects)

    header = f"{'':<44}" + "".join(f" | {e:<11}" for e in EXPERIMENTS)
    print(header + "\n" + f"{'(accuracy per axis, action-only baseline, %)':<44}"
          + " | acc   base" * len(EXPERIMENTS))
    with tempfile.TemporaryDirectory() as tmp:
        n = 0

        def measure(name: str, trials: list[dict], views: pa.Table) -> None:
            nonlocal n
            n += 1
            table = pa.Table.from_pylist(trials, schema=sim_table.schema)
            print(line(name, scores(scratch_run(Path(tmp) / f"r{n}", sim_run.root, views, table))),
                  flush=True)

        def effects_of(kinds) -> list[dict]:
            trials = sim
            for k in kinds:
                trials = swapped_trials(trials, real, ([*KINDS[k]], ["*"], ["*"]), None)
            return trials

        measure("SIM as it is", sim, sim_views)
        for kind in KINDS:
            measure(f"the robot's {kind}' effects", effects_of([kind]), sim_views)
            measure(f"the robot's {kind}' and objects' views", sim, views_with([kind]))
            measure(f"the robot's {kind}' effects and views", effects_of([kind]), views_with([kind]))
        both = list(KINDS)
        measure("the robot's effects, our views", effects_of(both), sim_views)
        measure("our effects, the robot's views", sim, views_with(both))
        measure("the robot's effects and views (the real pipeline)", effects_of(both), views_with(both))
        for text, patterns, axis in filters:
            measure(f"cells {text}", swapped_trials(sim, real, patterns, axis), sim_views)


if __name__ == "__main__":
    run_study(main, "accuracy_sources.py")
