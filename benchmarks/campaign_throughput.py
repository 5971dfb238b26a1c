"""Campaign throughput: trials/s and simulated seconds per wall second, side by side with
bare physics of the same trials, and the 2-worker speedup.

Run: ``python benchmarks/campaign_throughput.py [--repetitions 2] [--interleaved N]
[--physics-share N] [--resting]``. Uses the paper's design (6 manipulators x 2 objects x
4 actions) with fewer repetitions. The load average (``os.getloadavg``) is printed
beside every figure: the machine's cores may be shared, and a busy machine makes the
speedup over one worker meaningless.

The yardstick, "bare physics of the same scenes": every trial of the campaign
is run once more with ``mujoco.mj_step`` wrapped to record the physics state before its
first step (``mjSTATE_INTEGRATION``: time, positions, velocities, actuator states,
controls, warm start) and the control vector of every step; right after it (the model
still holds that trial's friction, mass and grasp) the recorded controls are replayed
open-loop from that state in a tight loop (copy the step's controls into ``d.ctrl``,
``mj_step``) on the same model, contacts and all. The replay is checked to end in the
very state the trial ended in (bit for bit), so it is the same motion through the same
contacts, and its wall time is what the campaign would cost if the physics were all
there was: no IK, no reach check, no per-period callbacks, no scene compilation, no
process start or table writing. The campaign's ratio is that replay time over the
campaign's whole wall time with one worker (scene builds included). Each campaign runs in
a fresh process (``fresh_campaign``), as ``collect`` would.

``--resting`` also prints an easier yardstick: ``mj_step`` of the resting
scene (arm at home, object placed) for each trial's simulated time. A resting scene's
steps are cheaper than a trial's (no motion, few contacts), so that ratio understates
the campaign. ``--physics-share`` times ``mj_step`` inside the trials themselves.

About 2 min at the default 3 repetitions (144 trials) on 2 cores, under 1 min at
``--repetitions 1``. Absolute times are printed for context only; the figures to compare
across machines are the ratios.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from icub_aff_sim.config import load_config  # noqa: E402
from icub_aff_sim.sim.trial import TrialRunner  # noqa: E402
from icub_aff_sim.storage.tables import read_trials  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def config_with(repetitions: int):
    text = (ROOT / "experiments" / "paper.toml").read_text()
    text = text.replace("repetitions = 10", f"repetitions = {repetitions}")
    path = Path(tempfile.mkdtemp()) / "bench.toml"
    path.write_text(text.replace('name = "paper"', 'name = "bench"'))
    return load_config(path)


def fresh_campaign(config, out: Path, workers: int) -> dict:
    """``run_campaign`` of ``config`` into ``out`` in a new Python process, as a ``collect``
    would run it: its imports and caches cold, whatever this process ran before (a driver
    that runs trials itself must not profit from the scenes the 1-worker run left here).
    Returns {"seconds", "ran"}: the campaign's own wall time, start-up excluded."""
    code = ("import json, sys; from icub_aff_sim.pipeline.campaign import run_campaign; "
            "from icub_aff_sim.config import load_config; "
            "s = run_campaign(load_config(sys.argv[1]), sys.argv[2], workers=int(sys.argv[3]), "
            "progress=False); print(json.dumps({'seconds': s.seconds, 'ran': s.ran}))")
    done = subprocess.run([sys.executable, "-c", code, str(config.source), str(out), str(workers)],
                          capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def bare_stepping(rows: list[dict]) -> float:
    """Wall time of plain mj_step over the same scenes and simulated time as the trials."""
    runner = TrialRunner()
    total = 0.0
    for r in rows:
        scene, _, _ = runner.scene(r["manipulator"], r["object"])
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


STATE = mujoco.mjtState.mjSTATE_INTEGRATION


def _state(m, d) -> np.ndarray:
    out = np.empty(mujoco.mj_stateSize(m, STATE))
    mujoco.mj_getState(m, d, out, STATE)
    return out


def recorded_trial(runner: TrialRunner, spec) -> tuple[dict, np.ndarray | None, np.ndarray, np.ndarray | None]:
    """Run ``spec`` with mj_step wrapped: its row, the physics state before its first step,
    the controls of every step (steps x nu) and the state after its last step (None and
    no controls for a trial that never stepped: unsafe, unreachable)."""
    scene, _, _ = runner.scene(spec.manipulator, spec.object)
    real = mujoco.mj_step
    start: list[np.ndarray] = []
    ctrls: list[np.ndarray] = []

    def recording(m, d):
        if d is not scene.data:
            raise AssertionError("a trial stepped another MjData than its scene's")
        if not start:
            start.append(_state(m, d))
        ctrls.append(d.ctrl.copy())
        real(m, d)

    mujoco.mj_step = recording
    try:
        row = runner.run(spec).row()
    finally:
        mujoco.mj_step = real
    if not start:
        return row, None, np.zeros((0, scene.model.nu)), None
    return row, start[0], np.array(ctrls), _state(scene.model, scene.data)


def replay(scene, start: np.ndarray, ctrls: np.ndarray) -> tuple[float, np.ndarray]:
    """Wall time of the open-loop replay of ``ctrls`` from ``start`` (a tight loop: the
    step's controls into d.ctrl, mj_step), and the state it ends in."""
    m, d = scene.model, scene.data
    mujoco.mj_setState(m, d, start, STATE)
    ctrl = d.ctrl
    step = mujoco.mj_step
    t = time.perf_counter()
    for c in ctrls:
        ctrl[:] = c
        step(m, d)
    return time.perf_counter() - t, _state(m, d)


def bare_replay(config, rows_expected: list[dict]) -> tuple[float, int, int, int]:
    """The yardstick: every trial of ``config`` recorded and replayed open-loop (module
    docstring). Checks each recorded trial's row against the campaign's and each
    replay's end state against the trial's. Returns (replay s, trials replayed, steps,
    replays that did not end in the trial's state)."""
    from icub_aff_sim.pipeline.campaign import trial_specs

    runner = TrialRunner(config.noise)
    expected = {r["trial_id"]: r for r in rows_expected}
    total = 0.0
    n = steps = mismatched = 0
    for spec in trial_specs(config):
        row, start, ctrls, end = recorded_trial(runner, spec)
        if not _same_row(row, expected[spec.trial_id]):
            raise AssertionError(f"{spec.trial_id}: the recorded run differs from the campaign's")
        if start is None:
            continue
        scene, _, _ = runner.scene(spec.manipulator, spec.object)
        seconds, state = replay(scene, start, ctrls)
        total += seconds
        n += 1
        steps += len(ctrls)
        mismatched += int(not np.array_equal(state, end))
    return total, n, steps, mismatched


def _same_row(a: dict, b: dict) -> bool:
    return all((x == y) or (isinstance(x, float) and isinstance(y, float) and np.isnan(x) and np.isnan(y))
               for x, y in ((a[k], b[k]) for k in a))


def load() -> str:
    one, five, _ = os.getloadavg()
    return f"[load average {one:.2f} (1 min), {five:.2f} (5 min)]"


def interleaved(config, limit: int) -> tuple[float, float, float, int]:
    """Trial execution against the bare physics of the same trial (its controls replayed
    open-loop, module docstring), alternated trial by trial in one process, so a load
    that comes and goes weighs on both alike. Scenes are built first (not timed).
    Returns (trial s, replay s, scene build s, trials replayed)."""
    from icub_aff_sim.pipeline.campaign import trial_specs

    runner = TrialRunner(config.noise)
    specs = trial_specs(config)[:: max(1, len(trial_specs(config)) // limit)][:limit]
    t = time.perf_counter()
    for s in specs:
        runner.scene(s.manipulator, s.object)
    build = time.perf_counter() - t
    trial_s = bare_s = 0.0
    n = 0
    for s in specs:
        t = time.perf_counter()
        row = runner.run(s).row()
        seconds = time.perf_counter() - t
        again, start, ctrls, end = recorded_trial(runner, s)
        if start is None:
            continue
        scene, _, _ = runner.scene(s.manipulator, s.object)
        bare, state = replay(scene, start, ctrls)
        if not (_same_row(row, again) and np.array_equal(state, end)):
            raise AssertionError(f"{s.trial_id}: the replay is not the trial's motion")
        trial_s += seconds
        bare_s += bare
        n += 1
    return trial_s, bare_s, build, n


def physics_share(config, limit: int) -> tuple[float, float, int, float, float]:
    """The trials' own physics: the time spent inside mj_step (timed around every call)
    over the trial execution time, for ``limit`` trials in one process (scenes built
    first, not timed). Bare stepping of a resting scene is no fair yardstick for this:
    a trial's steps (arm moving, contacts) cost more than a resting scene's. Returns
    (trial s, of it in mj_step s, trials, us per trial step, us per bare step)."""
    from icub_aff_sim.pipeline.campaign import trial_specs

    runner = TrialRunner(config.noise)
    all_specs = trial_specs(config)
    specs = all_specs[:: max(1, len(all_specs) // limit)][:limit]
    for s in specs:
        runner.scene(s.manipulator, s.object)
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
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repetitions", type=int, default=3)
    parser.add_argument("--interleaved", type=int, default=0, metavar="N",
                        help="also time N trials against their replayed controls, alternated trial by trial")
    parser.add_argument("--physics-share", type=int, default=0, metavar="N",
                        help="also time mj_step inside N trials: the share of trial time that is physics")
    parser.add_argument("--resting", action="store_true",
                        help="also the resting-scene yardstick (mj_step of the scene at rest)")
    args = parser.parse_args()
    config = config_with(args.repetitions)
    print(f"machine: {os.cpu_count()} CPUs {load()}")
    if args.physics_share:
        total, inside, n, per_step, per_bare = physics_share(config, args.physics_share)
        print(f"physics share, {n} trials: {inside:.2f} s of {total:.2f} s in mj_step = {inside / total:.2f} "
              f"of trial execution; a trial step costs {per_step:.0f} us, a resting "
              f"scene's step {per_bare:.0f} us {load()}")
    if args.interleaved:
        trial_s, bare_s, build, n = interleaved(config, args.interleaved)
        print(f"interleaved, {n} trials: bare physics (controls replayed) / trial execution = "
              f"{bare_s / trial_s:.2f} (scenes built beforehand in {build:.1f} s, not counted) {load()}")
    one = Path(tempfile.mkdtemp())
    s1 = argparse.Namespace(**fresh_campaign(config, one, 1))
    after_one = load()
    two = Path(tempfile.mkdtemp())
    s2 = argparse.Namespace(**fresh_campaign(config, two, 2))
    after_two = load()
    table = read_trials(one)
    all_rows = table.to_pylist()
    others = read_trials(two).to_pylist()  # NaN (a trial not attempted) equals NaN here
    assert len(all_rows) == len(others) and all(
        _same_row(a, b) for a, b in zip(all_rows, others, strict=True)), "1 and 2 workers disagree"
    print(f"campaign, 1 worker: {s1.seconds:.1f} s {after_one}; 2 workers: {s2.seconds:.1f} s "
          f"{after_two}", flush=True)
    rows = [r for r in all_rows if r["status"] == "ok"]
    sim = sum(r["sim_time"] for r in rows)
    bare, replayed, steps, mismatched = bare_replay(config, all_rows)
    print(f"{len(rows)} ok trials of {s1.ran} ({sim:.0f} s simulated, {sim / max(1, len(rows)):.1f} s "
          f"per ok trial)")
    print(f"campaign, 1 worker:   {s1.seconds:6.1f} s, {s1.ran / s1.seconds:6.2f} trials/s (scene builds "
          f"included) {after_one}")
    print(f"bare physics of the same trials (their controls replayed open-loop, {replayed} trials, "
          f"{steps} steps, {1e6 * bare / max(1, steps):.0f} us per step): {bare:6.1f} s; replays "
          f"ending in the trial's own state: {replayed - mismatched} of {replayed} {load()}")
    print(f"ratio bare physics / campaign: {bare / s1.seconds:.2f} (aim >= 0.6)")
    print(f"campaign, 2 workers:  {s2.seconds:6.1f} s, {s2.ran / s2.seconds:6.2f} trials/s; speedup over "
          f"1 worker {s1.seconds / s2.seconds:.2f} (aim >= 1.8) {after_two}")
    if args.resting:
        resting = bare_stepping(rows)
        print(f"resting-scene mj_step for the ok trials' simulated time: {resting:6.1f} s; ratio "
              f"{resting / s1.seconds:.2f} {load()}")
    for folder in (one, two):
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()
