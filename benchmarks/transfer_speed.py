"""Transfer speed: ``transfer_runs(SIM, REAL)`` cold against warm, side by side in one run.

Cold: a scratch copy of SIM without the transfer's files (``transfer-*``, ``real``), so
the transfer trains its two networks (SIM's own two are reused); warm: the same call
again, every network reused. Both alternate ``--repeats`` times (the cold copy made
afresh each time, outside the timing) and the fastest of each is kept (the machine may be shared: the fastest is the least disturbed).
Prints both and the ratio cold / warm: what the reuse of trained networks saves.

Run: ``python benchmarks/transfer_speed.py SIM_RUN REAL_RUN [--repeats 2]`` (SIM_RUN: a
``make reproduce`` run; REAL_RUN: an ``icub-aff-sim import-published`` of the published
dataset). Writes nothing into either run. About 10 s per repeat on 2 cores.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

from icub_aff_sim.learning.transfer import transfer_runs


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sim", type=Path, help="a simulated run (make reproduce)")
    parser.add_argument("real", type=Path, help="the imported real run (import-published)")
    parser.add_argument("--repeats", type=int, default=2, help="cold/warm pairs (default 2)")
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error(f"--repeats must be at least 1, got {args.repeats}")
    cold, warm = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeats):
            copy = Path(tmp) / f"sim-{i}"
            shutil.copytree(args.sim, copy, ignore=shutil.ignore_patterns("transfer-*", "real"))
            t = time.perf_counter()
            transfer_runs(copy, args.real)
            cold.append(time.perf_counter() - t)
            t = time.perf_counter()
            transfer_runs(copy, args.real)
            warm.append(time.perf_counter() - t)
            shutil.rmtree(copy)
    c, w = min(cold), min(warm)
    print(f"transfer {args.sim} -> {args.real}, fastest of {args.repeats}: cold {c:.2f} s, "
          f"warm {w:.2f} s; cold / warm {c / w:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
