"""The machine's own ceiling for 2 workers: bare ``mj_step`` of a trial scene (the rake
and the pear, arm at home) in one process, then in two processes at once, with nothing
of ours around it. ``campaign_throughput.py``'s 2-worker speedup can be no better than
this ratio; on a VM whose two vCPUs share a physical core it is well below 2. The
processes build their scenes first and start stepping together (a barrier), so neither
steps alone while the other is still importing.

    python benchmarks/core_scaling.py [--steps N]

About 15 s at the default 60,000 steps (two spawned processes each import MuJoCo).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import time


def _step(n: int, barrier, out) -> None:
    """Build the scene, wait until every process has built its own, then time ``n`` steps:
    the processes step at the same time, whichever started first."""
    import mujoco

    from icub_aff_sim.sim.scene import build_scene

    scene = build_scene("rake", "pear", object_xy=(-0.47, -0.19))
    scene.set_posture()
    m, d = scene.model, scene.data
    mujoco.mj_step(m, d, 100)
    barrier.wait()
    start = time.perf_counter()
    mujoco.mj_step(m, d, n)
    out.put(time.perf_counter() - start)


def _at_once(ctx, k: int, n: int) -> list[float]:
    """Each of ``k`` processes' stepping time, all started together after a barrier."""
    barrier, out = ctx.Barrier(k), ctx.SimpleQueue()
    procs = [ctx.Process(target=_step, args=(n, barrier, out)) for _ in range(k)]
    for p in procs:
        p.start()
    times = [out.get() for _ in procs]
    for p in procs:
        p.join()
    return times


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=60_000)
    args = parser.parse_args()
    ctx = mp.get_context("spawn")
    (one,) = _at_once(ctx, 1, args.steps)
    both = _at_once(ctx, 2, args.steps)
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg()[:2])
    print(f"machine: {os.cpu_count()} CPUs [load average {load} (1, 5 min)]")
    print(f"bare mj_step, {args.steps} steps: 1 process {one:.2f} s "
          f"({args.steps / one:,.0f} steps/s); 2 at once {max(both):.2f} s "
          f"(the slower of the two; the other {min(both):.2f} s)")
    print(f"2-process speedup of bare physics: {2 * one / max(both):.2f}x (the ceiling for 2 workers)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
