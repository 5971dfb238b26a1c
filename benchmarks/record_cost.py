"""Cost of ``collect --record``: the same campaign with and without per-step trajectories.

Run: ``python benchmarks/record_cost.py [--repetitions N] [--rounds N]``. Uses the paper's
design (6 manipulators x 2 objects x 4 actions) with fewer repetitions, one worker; the
two campaigns alternate ``--rounds`` times and the fastest of each is compared (this
machine is shared: the fastest round is the least disturbed). Checks that both give the
same trials table and that every trajectory ends at its trial's final position. About
1.5 min at the defaults (1 repetition: 48 trials, 2 pairs) on one core.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import pyarrow.compute as pc  # noqa: E402

# the paper config at a reduced repetition count: the same scenes as campaign_throughput.py
from campaign_throughput import config_with  # noqa: E402 (a sibling script of benchmarks/)
from icub_aff_sim.pipeline.campaign import run_campaign  # noqa: E402
from icub_aff_sim.sim.trajectory_table import read_trajectories  # noqa: E402
from icub_aff_sim.storage.tables import read_trials  # noqa: E402


def observer_time(config, count: int = 12) -> tuple[float, float, int]:
    """(seconds inside the recorder, seconds of the trials, samples) over ``count`` trials
    run in this process: the recorder's own cost, free of the machine's noise between runs."""
    from icub_aff_sim.pipeline.campaign import trial_specs
    from icub_aff_sim.sim.trajectory import TrajectoryRecorder
    from icub_aff_sim.sim.trial import TrialRunner

    runner = TrialRunner(config.noise)
    specs = trial_specs(config)[:: max(1, len(trial_specs(config)) // count)][:count]
    inside = total = 0.0
    samples = 0
    for spec in specs:
        rec = TrajectoryRecorder(spec.trial_id)

        def timed(phase, scene, rec=rec):
            nonlocal inside
            t = time.perf_counter()
            rec(phase, scene)
            inside += time.perf_counter() - t

        t = time.perf_counter()
        runner.run(spec, observer=timed)
        cols = rec.columns()
        total += time.perf_counter() - t
        samples += len(cols["step"])
    return inside, total, len(specs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repetitions", type=int, default=1)
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    config = config_with(args.repetitions)
    # warm caches (imports, meshes read from disk) before anything is timed
    run_campaign(config, Path(tempfile.mkdtemp()), workers=1, progress=False, limit=2)
    times = {False: [], True: []}
    runs = {}
    for _ in range(args.rounds):
        for record in (False, True):
            out = Path(tempfile.mkdtemp())
            t = time.perf_counter()
            s = run_campaign(config, out, workers=1, progress=False, record=record)
            times[record].append(time.perf_counter() - t)
            runs[record] = out
    n = s.ran
    plain, rec = min(times[False]), min(times[True])
    trials = read_trials(runs[True])
    assert trials.equals(read_trials(runs[False])), "--record changed the trials table"
    traj = read_trajectories(runs[True])
    for r in trials.to_pylist():
        if r["status"] in ("unsafe", "unreachable"):
            continue
        last = traj.filter(pc.equal(traj["trial_id"], r["trial_id"])).to_pylist()[-1]
        assert (last["object_x"], last["object_y"]) == (r["final_x"], r["final_y"]), r["trial_id"]
    size = sum(p.stat().st_size for p in (runs[True] / "trajectories").glob("*.parquet"))
    print(f"machine: {os.cpu_count()} CPUs; {n} trials, 1 worker, fastest of {args.rounds} rounds")
    print(f"without --record: {plain:6.2f} s ({1000 * plain / n:5.0f} ms per trial)")
    print(f"with --record:    {rec:6.2f} s ({1000 * rec / n:5.0f} ms per trial); "
          f"{traj.num_rows} samples, {size / 1e6:.2f} MB of Parquet")
    inside, total, k = observer_time(config)
    print(f"inside the recorder (in-process, {k} trials): {1000 * inside / k:.1f} ms per trial, "
          f"{100 * inside / total:.1f}% of the trials' time")
    print(f"cost of recording: {1000 * (rec - plain) / n:+.0f} ms per trial; ratio "
          f"{rec / plain:.2f} (aim <= 1.3); same trials table; every trajectory ends at its "
          "trial's final position")


if __name__ == "__main__":
    main()
