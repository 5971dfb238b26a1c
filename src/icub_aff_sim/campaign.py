"""Campaigns: a config expanded into trials with stable ids and seeds, run on an executor.

- Ids are ``<manipulator>-<object>-<action>-<repetition>``; a trial's seed is a hash of
  the experiment seed and its id, so neither the number of workers nor the order in
  which they finish changes any trial.
- Executors: ``local`` (worker processes started with *spawn*: each makes its own MuJoCo
  and EGL state) and ``ray`` (the same trials as Ray tasks; optional extra).
- Results go to ``RUN/trials/part-*.parquet``, written atomically by this process alone
  every few trials; a campaign killed at any moment (even ``kill -9``) loses at most the
  trials not yet written, and the same command finishes it: trials already in RUN are
  skipped, so every trial id ends up in exactly one row.
- With ``record``, each trial's per-step trajectory (trajectory.py, 25 Hz) goes to
  ``RUN/trajectories/part-*.parquet``, written just before the trial rows of the same
  trials, so a trial row always has its trajectory; a rerun with ``record`` also
  records the trials already in RUN without one (re-simulated: the rows are equal).
- ``RUN/manifest.json`` records the format version, package version and config hash;
  a RUN holding a different experiment is refused, never mixed.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing as mp
import os
import time
from collections import Counter
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

from . import __version__
from .config import ExperimentConfig, NoiseConfig
from .dataset import (
    atomic_write_bytes,
    atomic_write_json,
    read_trials,
    recorded_trial_ids,
    trajectories_table,
    trials_table,
    write_trajectories_part,
    write_trials_part,
)
from .errors import ConfigError, DatasetError
from .trial import TrialRunner, TrialSpec

FORMAT_VERSION = 1
#: Results are flushed to a part file after this many trials or this many seconds
#: (ICUB_AFF_SIM_FLUSH_EVERY overrides the count, e.g. for tests of kill -9).
FLUSH_EVERY = int(os.environ.get("ICUB_AFF_SIM_FLUSH_EVERY", "24"))
FLUSH_SECONDS = 20.0


def trial_seed(experiment_seed: int, trial_id: str) -> int:
    """A 63-bit seed from the experiment seed and the trial id (stable across machines)."""
    digest = hashlib.sha256(f"{experiment_seed}:{trial_id}".encode()).digest()
    return int.from_bytes(digest[:8], "little") >> 1


def trial_specs(config: ExperimentConfig) -> list[TrialSpec]:
    """Every trial of the config, in a stable order."""
    c = config.campaign
    specs = []
    for man in c.manipulators:
        for obj in c.objects:
            for action in c.actions:
                for rep in range(c.repetitions):
                    tid = f"{man}-{obj}-{action}-{rep:03d}"
                    specs.append(TrialSpec(tid, man, obj, action, rep, trial_seed(config.seed, tid)))
    return specs


# --- run directory --------------------------------------------------------------------


def manifest(config: ExperimentConfig) -> dict:
    return {
        "format_version": FORMAT_VERSION,
        "package": "icub-aff-sim",
        "package_version": __version__,
        "config_hash": config.digest(),
        "experiment": config.name,
        "config": config.as_dict(),
        "trials": len(trial_specs(config)),
        "trial_columns_units": "positions and effects in the iCub root frame [m]",
    }


def prepare_run(run_dir: Path, config: ExperimentConfig) -> None:
    """Create RUN or check that it holds this very experiment; write the manifest."""
    run_dir = Path(run_dir)
    path = run_dir / "manifest.json"
    if path.exists():
        try:
            old = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise DatasetError(f"{path} is unreadable ({exc}); move it away or choose another --out") from None
        if old.get("format_version") != FORMAT_VERSION:
            raise DatasetError(
                f"{run_dir} was written by format version {old.get('format_version')}, this is "
                f"{FORMAT_VERSION}; choose another --out"
            )
        if old.get("config_hash") != config.digest():
            raise ConfigError(
                f"{run_dir} holds a different experiment ({old.get('experiment')!r}, config hash "
                f"{old.get('config_hash')}, this config {config.digest()}); refusing to mix them: "
                "choose another --out"
            )
    elif run_dir.exists() and any(run_dir.iterdir()) and (run_dir / "trials").exists():
        raise ConfigError(f"{run_dir} has trials but no manifest.json; choose another --out")
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "trials").mkdir(exist_ok=True)
    atomic_write_json(path, manifest(config))
    if config.source and Path(config.source).is_file():
        atomic_write_bytes(run_dir / "config.toml", Path(config.source).read_bytes())


def done_trial_ids(run_dir: Path) -> set[str]:
    table = read_trials(run_dir)
    return set(table.column("trial_id").to_pylist())


def _unrecorded(run_dir: Path, done: set[str]) -> set[str]:
    """Trials in RUN that were attempted but have no trajectory there."""
    if not done:
        return set()
    table = read_trials(run_dir)
    attempted = {t for t, s in zip(table.column("trial_id").to_pylist(),
                                   table.column("status").to_pylist(), strict=True)
                 if s not in NOT_ATTEMPTED}
    return attempted - recorded_trial_ids(run_dir)


# --- executors ----------------------------------------------------------------------

_RUNNER: TrialRunner | None = None
_RECORD = False
#: Trial statuses with no steps to record: the trial was not attempted.
NOT_ATTEMPTED = ("unsafe", "unreachable")


def _init_worker(noise: NoiseConfig, record: bool = False) -> None:
    """Per worker: one TrialRunner, and one BLAS/OpenMP thread.

    Each worker is one core's worth of work: BLAS threads would oversubscribe the
    cores, and a thread count that differed between runs could change the rounding of
    the IK's linear algebra, and with it the trials.
    """
    global _RUNNER, _RECORD
    from threadpoolctl import threadpool_limits

    os.environ.setdefault("MUJOCO_GL", "egl")
    threadpool_limits(1)
    _RUNNER = TrialRunner(noise)
    _RECORD = record


def _run_one(spec: TrialSpec) -> dict:
    """The trial's row; when recording, with its trajectory's columns under "_trajectory"."""
    assert _RUNNER is not None
    if not _RECORD:
        return _RUNNER.run(spec).row()
    from .trajectory import TrajectoryRecorder

    recorder = TrajectoryRecorder(spec.trial_id)
    row = _RUNNER.run(spec, observer=recorder).row()
    row["_trajectory"] = recorder.columns()
    return row


def _local(specs: list[TrialSpec], noise: NoiseConfig, workers: int,
           record: bool = False) -> Iterator[dict]:
    if workers == 1:
        _init_worker(noise, record)
        for spec in specs:
            yield _run_one(spec)
        return
    ctx = mp.get_context("spawn")
    with ctx.Pool(workers, initializer=_init_worker, initargs=(noise, record)) as pool:
        # group by scene so each worker reuses its compiled scenes
        yield from pool.imap_unordered(_run_one, specs, chunksize=4)


def _ray(specs: list[TrialSpec], noise: NoiseConfig, workers: int,
         record: bool = False) -> Iterator[dict]:
    try:
        import ray
    except ImportError:
        raise ConfigError(
            "--executor ray needs Ray: pip install -e '.[ray]' (or pip install ray)"
        ) from None
    started = False
    if not ray.is_initialized():
        address = os.environ.get("RAY_ADDRESS")
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        started = True

    @ray.remote
    class Worker:
        def __init__(self, noise, record):
            _init_worker(noise, record)

        def run(self, batch):
            return [_run_one(s) for s in batch]

    try:
        actors = [Worker.remote(noise, record) for _ in range(workers)]
        batches = [specs[i : i + 4] for i in range(0, len(specs), 4)]
        pending = {}
        queue = list(batches)
        for actor in actors:
            if queue:
                pending[actor.run.remote(queue.pop(0))] = actor
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            actor = pending.pop(ready[0])
            yield from ray.get(ready[0])
            if queue:
                pending[actor.run.remote(queue.pop(0))] = actor
    finally:
        if started:
            ray.shutdown()


EXECUTORS: dict[str, Callable[[list[TrialSpec], NoiseConfig, int], Iterable[dict]]] = {
    "local": _local,
    "ray": _ray,
}


@dataclass
class CampaignSummary:
    total: int
    skipped: int  # already in RUN before this call
    ran: int
    counts: Counter
    seconds: float


def run_campaign(
    config: ExperimentConfig,
    run_dir: Path,
    workers: int = 1,
    executor: str = "local",
    limit: int | None = None,
    progress: bool = True,
    record: bool = False,
) -> CampaignSummary:
    """Run every trial of ``config`` not yet in ``run_dir``; see the module docstring."""
    from .progress import Progress

    if executor not in EXECUTORS:
        raise ConfigError(f"unknown executor {executor!r}; known: {', '.join(EXECUTORS)}")
    if workers < 1:
        raise ConfigError(f"--workers must be at least 1, got {workers}")
    if limit is not None and limit < 0:
        raise ConfigError(f"--limit must be 0 or more, got {limit}")
    run_dir = Path(run_dir)
    prepare_run(run_dir, config)
    specs = trial_specs(config)
    done = done_trial_ids(run_dir)
    todo = [s for s in specs if s.trial_id not in done]
    if record:  # trials in RUN without a trajectory run again, for it alone
        unrecorded = _unrecorded(run_dir, done)
        todo = [s for s in specs if s.trial_id not in done or s.trial_id in unrecorded]
    if limit is not None:
        todo = todo[:limit]
    counts: Counter = Counter()
    start = time.perf_counter()
    buffer: list[dict] = []
    last_flush = time.perf_counter()
    part_no = [len(list((run_dir / "trials").glob("part-*.parquet")))]

    trajectories: list[dict] = []

    def flush() -> None:
        if trajectories:  # first: a trial row in RUN always has its trajectory
            stamp = f"{part_no[0]:05d}-{os.getpid()}-{time.time_ns()}"
            write_trajectories_part(trajectories_table(trajectories),
                                    run_dir / "trajectories" / f"part-{stamp}.parquet")
            trajectories.clear()
            if not buffer:
                part_no[0] += 1
        if buffer:
            stamp = f"{part_no[0]:05d}-{os.getpid()}-{time.time_ns()}"
            write_trials_part(trials_table(sorted(buffer, key=lambda r: r["trial_id"])),
                              run_dir / "trials" / f"part-{stamp}.parquet")
            part_no[0] += 1
            buffer.clear()

    rerun = sum(s.trial_id in done for s in todo)  # run again to record them
    stored = ({r["trial_id"]: r for r in read_trials(run_dir).to_pylist()} if rerun else {})
    differs: list[str] = []  # re-simulated trials that did not end where RUN says
    bar = Progress(len(specs), "collect", "trial", initial=len(done) - rerun, enabled=progress)
    try:
        run = EXECUTORS[executor]
        n_workers = min(workers, max(1, len(todo)))
        rows = (run(todo, config.noise, n_workers, record=True) if record
                else run(todo, config.noise, n_workers))
        for row in rows:
            trajectory = row.pop("_trajectory", None)
            old = stored.get(row["trial_id"])
            if old is not None and (old["final_x"], old["final_y"]) != (row["final_x"], row["final_y"]):
                differs.append(f"{row['trial_id']} ends at ({row['final_x']!r}, {row['final_y']!r}), "
                               f"RUN says ({old['final_x']!r}, {old['final_y']!r})")
            elif trajectory is not None:
                trajectories.append(trajectory)
            if row["trial_id"] not in done:
                buffer.append(row)
            counts[row["status"]] += 1
            bar.update(1, counts)
            if max(len(buffer), len(trajectories)) >= FLUSH_EVERY or time.perf_counter() - last_flush > FLUSH_SECONDS:
                flush()
                last_flush = time.perf_counter()
    finally:
        flush()
        bar.close()
    if differs:
        raise DatasetError(
            f"{len(differs)} trials of {run_dir} simulated again for their trajectories ended "
            f"elsewhere than the run says (another simulator or package version?), their "
            f"trajectories were not written: {differs[0]}" + (" ..." if len(differs) > 1 else ""))
    return CampaignSummary(len(specs), len(done), len(todo), counts,
                           time.perf_counter() - start)
