"""Campaign throughput: trials/s and simulated seconds per wall second, side by side with
bare ``mj_step`` of the same scenes for the same simulated time, and the 2-worker speedup.

Run: ``python benchmarks/campaign_throughput.py [--repetitions 2] [--interleaved N]
[--physics-share N]``. Uses the paper's design (6 manipulators x 2 objects x 4 actions)
with fewer repetitions. ``--physics-share`` times ``mj_step`` inside the trials
themselves: a resting scene's steps are cheaper than a trial's (no motion, few
contacts), so the bare-stepping ratio understates how much of a trial is physics.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402

from icub_aff_sim.campaign import run_campaign  # noqa: E402
from icub_aff_sim.config import load_config  # noqa: E402
from icub_aff_sim.dataset import read_trials  # noqa: E402
from icub_aff_sim.trial import TrialRunner  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def config_with(repetitions: int):
    text = (ROOT / "experiments" / "paper.toml").read_text()
    text = text.replace("repetitions = 10", f"repetitions = {repetitions}")
    path = Path(tempfile.mkdtemp()) / "bench.toml"
    path.write_text(text.replace('name = "paper"', 'name = "bench"'))
    return load_config(path)


def bare_stepping(rows: list[dict]) -> float:
    """Wall time of plain mj_step over the same scenes and simulated time as the trials."""
    runner = TrialRunner()
    total = 0.0
    for r in rows:
        scene, _, _ = runner._scene(r["manipulator"], r["object"])
        m, d = scene.model, scene.data
        mujoco.mj_resetData(m, d)
        scene.set_posture()
        scene.place_object(r["init_x"], r["init_y"])
        steps = round(r["sim_time"] / m.opt.timestep)
        t = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(m, d)
        total += time.perf_counter() - t
    return total


def interleaved(config, limit: int) -> tuple[float, float, float, int]:
    """Trial execution against bare mj_step of the same scene and simulated time,
    alternated trial by trial in one process, so a load that comes and goes weighs on
    both alike. Scenes are built first (not timed). Returns (trial s, bare s, scene build
    s, trials)."""
    from icub_aff_sim.campaign import trial_specs

    runner = TrialRunner(config.noise)
    specs = trial_specs(config)[:: max(1, len(trial_specs(config)) // limit)][:limit]
    t = time.perf_counter()
    for s in specs:
        runner._scene(s.manipulator, s.object)
    build = time.perf_counter() - t
    trial_s = bare_s = 0.0
    n = 0
    for s in specs:
        t = time.perf_counter()
        r = runner.run(s)
        trial_s += time.perf_counter() - t
        if r.status != "ok":
            continue
        n += 1
        bare_s += bare_stepping([r.row()])
    return trial_s, bare_s, build, n


def physics_share(config, limit: int) -> tuple[float, float, int, float, float]:
    """The trials' own physics: the time spent inside mj_step (timed around every call)
    over the trial execution time, for ``limit`` trials in one process (scenes built
    first, not timed). Bare stepping of a resting scene is no fair yardstick for this:
    a trial's steps (arm moving, contacts) cost more than a resting scene's. Returns
    (trial s, of it in mj_step s, trials, us per trial step, us per bare step)."""
    from icub_aff_sim.campaign import trial_specs

    runner = TrialRunner(config.noise)
    all_specs = trial_specs(config)
    specs = all_specs[:: max(1, len(all_specs) // limit)][:limit]
    for s in specs:
        runner._scene(s.manipulator, s.object)
    real_step = mujoco.mj_step
    inside = [0.0, 0]

    def timed_step(m, d):
        t = time.perf_counter()
        real_step(m, d)
        inside[0] += time.perf_counter() - t
        inside[1] += 1

    mujoco.mj_step = timed_step
    rows = []
    try:
        t = time.perf_counter()
        for s in specs:
            rows.append(runner.run(s).row())
        total = time.perf_counter() - t
    finally:
        mujoco.mj_step = real_step
    ok = [r for r in rows if r["status"] == "ok"]
    bare = bare_stepping(ok)
    bare_steps = sum(round(r["sim_time"] / 0.002) for r in ok)
    return total, inside[0], len(specs), 1e6 * inside[0] / max(1, inside[1]), 1e6 * bare / max(1, bare_steps)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repetitions", type=int, default=4)
    parser.add_argument("--interleaved", type=int, default=0, metavar="N",
                        help="also time N trials against bare stepping, alternated trial by trial")
    parser.add_argument("--physics-share", type=int, default=0, metavar="N",
                        help="also time mj_step inside N trials: the share of trial time that is physics")
    args = parser.parse_args()
    config = config_with(args.repetitions)
    if args.physics_share:
        total, inside, n, per_step, per_bare = physics_share(config, args.physics_share)
        print(f"physics share, {n} trials: {inside:.2f} s of {total:.2f} s in mj_step = {inside / total:.2f} "
              f"of trial execution (aim >= 0.6); a trial step costs {per_step:.0f} us, a resting "
              f"scene's step {per_bare:.0f} us")
    if args.interleaved:
        trial_s, bare_s, build, n = interleaved(config, args.interleaved)
        print(f"interleaved, {n} ok trials: bare mj_step / trial execution = {bare_s / trial_s:.2f} "
              f"(scenes built beforehand in {build:.1f} s, not counted)")
    one = Path(tempfile.mkdtemp())
    s1 = run_campaign(config, one, workers=1, progress=False)
    two = Path(tempfile.mkdtemp())
    s2 = run_campaign(config, two, workers=2, progress=False)
    table = read_trials(one)
    assert table.equals(read_trials(two)), "1 and 2 workers disagree"
    rows = [r for r in table.to_pylist() if r["status"] == "ok"]
    sim = sum(r["sim_time"] for r in rows)
    bare = bare_stepping(rows)
    print(f"machine: {os.cpu_count()} CPUs; {len(rows)} ok trials of {s1.ran} "
          f"({sim:.0f} s simulated, {sim / max(1, len(rows)):.1f} s per trial)")
    print(f"campaign, 1 worker:   {s1.ran / s1.seconds:6.2f} trials/s, "
          f"{sim / s1.seconds:5.2f} simulated s per wall s (includes scene builds)")
    print(f"bare mj_step, same scenes and simulated time: {sim / bare:5.2f} simulated s per wall s")
    print(f"ratio campaign / bare stepping: {bare / s1.seconds:.2f} (aim >= 0.5)")
    print(f"campaign, 2 workers:  {s2.ran / s2.seconds:6.2f} trials/s; speedup over 1 worker "
          f"{s1.seconds / s2.seconds:.2f} (aim >= 1.8)")


if __name__ == "__main__":
    main()
