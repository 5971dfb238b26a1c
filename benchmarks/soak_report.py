"""The physics soak's numbers from a run of experiments/soak.toml.

    icub-aff-sim collect --config experiments/soak.toml --out runs/soak --workers 2
    python benchmarks/soak_report.py runs/soak

Prints the status counts, the unstable rate (target <= 0.5%) per object, every unstable
or error trial with its reason, how many objects left the table, the largest ok effect,
ok pushes that moved the object toward the robot (impossible: a push moves it away), and
non-ok rows that carry a finite effect (there must be none: they record NaN).
"""

from __future__ import annotations

import math
import sys
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from icub_aff_sim.core.errors import IcubAffSimError  # noqa: E402
from icub_aff_sim.storage.rundir import RunDir  # noqa: E402

#: An ok push that brings the object this much closer to the robot is a glitch [m].
PUSH_TOWARD_ROBOT = 0.05


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if args in (["-h"], ["--help"]):
        print(__doc__)
        return 0
    if len(args) != 1:
        print(__doc__)
        return 2
    try:
        rows = RunDir(Path(args[0])).require_run().trials().to_pylist()
    except IcubAffSimError as exc:
        print(f"soak_report: error: {exc}", file=sys.stderr)
        return 2
    counts = Counter(r["status"] for r in rows)
    n = len(rows)
    print(f"{n} rows, {len({r['trial_id'] for r in rows})} unique trial ids: "
          + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    print(f"unstable: {counts['unstable']} = {100 * counts['unstable'] / max(n, 1):.2f}% (target <= 0.5%)")
    for obj in sorted({r["object"] for r in rows}):
        of = [r for r in rows if r["object"] == obj]
        print(f"  {obj}: {sum(r['status'] == 'unstable' for r in of)} unstable of {len(of)}")
    for r in rows:
        if r["status"] in ("unstable", "error"):
            print(f"  {r['trial_id']}: {r['status']}: {r['reason'][:160]}")
    print("objects that left the table:", sum("left the table" in r["reason"] for r in rows))
    ok = [r for r in rows if r["status"] == "ok"]
    if ok:
        big = max(ok, key=lambda r: math.hypot(r["dx"], r["dy"]))
        print(f"largest ok effect: {100 * math.hypot(big['dx'], big['dy']):.1f} cm ({big['trial_id']})")
    toward = [r["trial_id"] for r in ok if r["action"] == "push" and r["dx"] > PUSH_TOWARD_ROBOT]
    print(f"ok pushes moving the object > {100 * PUSH_TOWARD_ROBOT:.0f} cm toward the robot: {len(toward)}",
          *toward)
    finite = sum(1 for r in rows if r["status"] != "ok" and not math.isnan(r["dx"]))
    print("non-ok rows with a finite effect:", finite)
    return 0


if __name__ == "__main__":
    sys.exit(main())
