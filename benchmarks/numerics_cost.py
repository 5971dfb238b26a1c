"""What the pinned numerics cost: campaign throughput pinned against the CPU's own kernels.

Runs `icub-aff-sim collect` of the paper design at a few repetitions, once with the pinned
kernels (the command line's default) and once with ``ICUB_AFF_SIM_NUMERICS=native`` and
none of the pinned variables (OpenBLAS, glibc's libm and NumPy choosing by CPU model),
alternating, each in a fresh run directory; prints trials per second of each and their
ratio, with the load average beside it (a busy machine blurs small ratios).

    python benchmarks/numerics_cost.py [--repetitions N] [--rounds N] [--workers N]

Each campaign is a fresh ``collect`` of 48 trials per repetition: about 15 s with 2
workers, so the defaults (1 repetition, 3 pairs) take about 1.5 min.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from icub_aff_sim.core import numerics

ROOT = Path(__file__).resolve().parents[1]
PINNED_VARIABLES = (*numerics.VARIABLES, numerics.NOTED)


def _campaign(config: Path, workers: int, native: bool) -> float:
    env = {k: v for k, v in os.environ.items() if k not in PINNED_VARIABLES}
    if native:
        env["ICUB_AFF_SIM_NUMERICS"] = "native"
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "icub_aff_sim.cli", "collect", "--config",
                        str(config), "--out", out, "--workers", str(workers), "--quiet"],
                       env=env, check=True, stdout=subprocess.DEVNULL)
        return time.perf_counter() - start


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repetitions", type=int, default=1, help="of the paper design (48 trials each)")
    p.add_argument("--rounds", type=int, default=3, help="pinned/native pairs, alternating")
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args(argv)
    if args.repetitions < 1 or args.rounds < 1 or args.workers < 1:
        print("numerics_cost.py: --repetitions, --rounds and --workers must be at least 1",
              file=sys.stderr)
        return 2
    text = (ROOT / "experiments" / "paper.toml").read_text()
    text = text.replace("repetitions = 10", f"repetitions = {args.repetitions}")
    config = Path(tempfile.mkdtemp()) / "bench.toml"
    config.write_text(text.replace('name = "paper"', 'name = "bench"'))
    trials = 48 * args.repetitions
    times: dict[bool, list[float]] = {False: [], True: []}
    for r in range(args.rounds):
        for native in ((False, True) if r % 2 == 0 else (True, False)):
            times[native].append(_campaign(config, args.workers, native))
            label = "native" if native else "pinned"
            print(f"pass {r + 1} {label}: {times[native][-1]:.1f} s "
                  f"(load {os.getloadavg()[0]:.2f})", flush=True)
    pinned, native = min(times[False]), min(times[True])
    print(f"{trials} trials, {args.workers} workers, best of {args.rounds}: pinned "
          f"{trials / pinned:.2f} trials/s, native {trials / native:.2f} trials/s; "
          f"pinned/native throughput {native / pinned:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
