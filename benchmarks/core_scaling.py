"""The machine's own ceiling for 2 workers: bare ``mj_step`` of a trial scene (the rake
and the pear, arm at home) in one process, then in two processes at once, with nothing
of ours around it. ``campaign_throughput.py``'s 2-worker speedup can be no better than
this ratio; on a VM whose two vCPUs share a physical core it is well below 2.

    python benchmarks/core_scaling.py [--steps N]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import time


def _step(n: int) -> float:
    import mujoco

    from icub_aff_sim.scene import build_scene

    scene = build_scene("rake", "pear", object_xy=(-0.47, -0.19))
    scene.set_posture()
    m, d = scene.model, scene.data
    mujoco.mj_step(m, d, 100)
    start = time.perf_counter()
    mujoco.mj_step(m, d, n)
    return time.perf_counter() - start


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=60_000)
    args = parser.parse_args()
    ctx = mp.get_context("spawn")
    with ctx.Pool(1) as pool:
        one = pool.apply(_step, (args.steps,))
    with ctx.Pool(2) as pool:
        start = time.perf_counter()
        both = pool.map(_step, [args.steps, args.steps])
        wall = time.perf_counter() - start
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg()[:2])
    print(f"machine: {os.cpu_count()} CPUs [load average {load} (1, 5 min)]")
    print(f"bare mj_step, {args.steps} steps: 1 process {one:.2f} s "
          f"({args.steps / one:,.0f} steps/s); 2 at once {max(both):.2f} s each (wall {wall:.2f} s)")
    print(f"2-process speedup of bare physics: {2 * one / max(both):.2f}x (the ceiling for 2 workers)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
