"""Campaigns: a config expanded into trials with stable ids and seeds, run on an executor.

- Ids are ``<manipulator>-<object>-<action>-<repetition>``; a trial's seed is a hash of
  the experiment seed and its id, so neither the number of workers nor the order in
  which they finish changes any trial.
- Executors: ``local`` (worker processes started with *spawn*: each makes its own MuJoCo
  and EGL state; one task per scene, so a worker compiles a scene once) and ``ray`` (the
  same trials as Ray tasks; optional extra).
- A config's ``[tool_family]`` adds its generated tools after the listed manipulators
  (family.py); prepare_run writes them into RUN/assets/tools and workers load them from
  there.
- Results go to ``RUN/trials/part-*.parquet``, written atomically by this process alone
  every few trials; a campaign killed at any moment (even ``kill -9``) loses at most the
  trials not yet written, and the same command finishes it: trials already in RUN are
  skipped, so every trial id ends up in exactly one row.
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
    trials_table,
    write_trials_part,
)
from .errors import ConfigError, DatasetError
from .trial import TrialRunner, TrialSpec
from .vocabulary import manipulator

FORMAT_VERSION = 1
#: Results are flushed to a part file after this many trials or this many seconds
#: (ICUB_AFF_SIM_FLUSH_EVERY overrides the count, e.g. for tests of kill -9).
FLUSH_EVERY = int(os.environ.get("ICUB_AFF_SIM_FLUSH_EVERY", "24"))
FLUSH_SECONDS = 20.0


def trial_seed(experiment_seed: int, trial_id: str) -> int:
    """A 63-bit seed from the experiment seed and the trial id (stable across machines)."""
    digest = hashlib.sha256(f"{experiment_seed}:{trial_id}".encode()).digest()
    return int.from_bytes(digest[:8], "little") >> 1


def campaign_manipulators(config: ExperimentConfig) -> tuple[str, ...]:
    """The listed manipulators, then the tools of the config's family (``<prefix>-NNN``)."""
    if config.tool_family is None:
        return config.campaign.manipulators
    from .family import generate_family

    return config.campaign.manipulators + generate_family(config.tool_family).names


def trial_specs(config: ExperimentConfig) -> list[TrialSpec]:
    """Every trial of the config, in a stable order: the listed manipulators, then the
    family's tools (each with every object and action of the campaign); tools repeat
    ``tool_repetitions`` times when it is set."""
    c = config.campaign
    specs = []
    for man in campaign_manipulators(config):
        family_tool = man not in c.manipulators
        reps = (c.tool_repetitions if c.tool_repetitions is not None
                and (family_tool or manipulator(man).is_tool) else c.repetitions)
        for obj in c.objects:
            for action in c.actions:
                for rep in range(reps):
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
    from .family import prepare_family

    prepare_family(config.tool_family, run_dir)  # RUN/assets/tools, and the names known here
    atomic_write_json(path, manifest(config))
    if config.source and Path(config.source).is_file():
        atomic_write_bytes(run_dir / "config.toml", Path(config.source).read_bytes())


def done_trial_ids(run_dir: Path) -> set[str]:
    table = read_trials(run_dir)
    return set(table.column("trial_id").to_pylist())


# --- executors ----------------------------------------------------------------------

_RUNNER: TrialRunner | None = None


def _init_worker(noise: NoiseConfig, family_dir: str | None = None) -> None:
    """Per worker: one TrialRunner, and one BLAS/OpenMP thread.

    Each worker is one core's worth of work: BLAS threads would oversubscribe the
    cores, and a thread count that differed between runs could change the rounding of
    the IK's linear algebra, and with it the trials.
    """
    global _RUNNER
    from threadpoolctl import threadpool_limits

    os.environ.setdefault("MUJOCO_GL", "egl")
    threadpool_limits(1)
    if family_dir is not None:  # the run's tool family (RUN/assets/tools), in this process too
        from .family import use_tools_dir

        use_tools_dir(Path(family_dir))
    _RUNNER = TrialRunner(noise)


def _run_one(spec: TrialSpec) -> dict:
    assert _RUNNER is not None
    return _RUNNER.run(spec).row()


#: Trials of one scene handed to a worker at once.
SCENE_BATCH = 20


def scene_batches(specs: list[TrialSpec], size: int = SCENE_BATCH) -> list[list[TrialSpec]]:
    """The specs grouped by scene (manipulator, object), in their order, in batches of at
    most ``size``."""
    groups: dict[tuple[str, str], list[TrialSpec]] = {}
    for s in specs:
        groups.setdefault((s.manipulator, s.object), []).append(s)
    return [g[i : i + size] for g in groups.values() for i in range(0, len(g), size)]


def _run_batch(specs: list[TrialSpec]) -> list[dict]:
    return [_run_one(s) for s in specs]


def _local(specs: list[TrialSpec], noise: NoiseConfig, workers: int,
           family_dir: str | None = None) -> Iterator[dict]:
    if workers == 1:
        _init_worker(noise, family_dir)
        for spec in specs:
            yield _run_one(spec)
        return
    ctx = mp.get_context("spawn")
    with ctx.Pool(workers, initializer=_init_worker, initargs=(noise, family_dir)) as pool:
        # one task per scene (at most SCENE_BATCH trials): a worker compiles a scene once
        # and runs its trials, instead of every worker compiling every scene
        for rows in pool.imap_unordered(_run_batch, scene_batches(specs)):
            yield from rows


def _ray(specs: list[TrialSpec], noise: NoiseConfig, workers: int,
         family_dir: str | None = None) -> Iterator[dict]:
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
        def __init__(self, noise, family_dir):
            _init_worker(noise, family_dir)

        def run(self, batch):
            return [_run_one(s) for s in batch]

    try:
        actors = [Worker.remote(noise, family_dir) for _ in range(workers)]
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
) -> CampaignSummary:
    """Run every trial of ``config`` not yet in ``run_dir``; see the module docstring."""
    from tqdm import tqdm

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
    if limit is not None:
        todo = todo[:limit]
    counts: Counter = Counter()
    start = time.perf_counter()
    buffer: list[dict] = []
    last_flush = time.perf_counter()
    part_no = [len(list((run_dir / "trials").glob("part-*.parquet")))]

    def flush() -> None:
        if buffer:
            stamp = f"{part_no[0]:05d}-{os.getpid()}-{time.time_ns()}"
            write_trials_part(trials_table(sorted(buffer, key=lambda r: r["trial_id"])),
                              run_dir / "trials" / f"part-{stamp}.parquet")
            part_no[0] += 1
            buffer.clear()

    bar = tqdm(total=len(specs), initial=len(done),
               unit="trial", disable=not progress, desc="collect", smoothing=0.05)
    try:
        from .family import active_folder

        folder = active_folder()
        extra = {} if folder is None else {"family_dir": str(folder)}
        for row in EXECUTORS[executor](todo, config.noise, min(workers, max(1, len(todo))), **extra):
            buffer.append(row)
            counts[row["status"]] += 1
            bar.update(1)
            bar.set_postfix({k: counts[k] for k in sorted(counts)}, refresh=False)
            if len(buffer) >= FLUSH_EVERY or time.perf_counter() - last_flush > FLUSH_SECONDS:
                flush()
                last_flush = time.perf_counter()
    finally:
        flush()
        bar.close()
    return CampaignSummary(len(specs), len(done), len(todo), counts,
                           time.perf_counter() - start)
