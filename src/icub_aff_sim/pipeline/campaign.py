"""Campaigns: a config expanded into trials with stable ids and seeds, run on an executor.

- Ids are ``<manipulator>-<object>-<action>-<repetition>``; a trial's seed is a hash of
  the experiment seed and its id, so neither the number of workers nor the order in
  which they finish changes any trial.
- Executors (executors.py): ``local`` (the driver and N - 1 *spawn* worker processes,
  a scene's trials batched so a worker compiles it once) and ``ray`` (the same trials
  as Ray tasks; optional extra).
- A config's ``[tool_family]`` adds its generated tools after the listed manipulators
  (sim/tool_family.py); prepare_run writes them into RUN/assets/tools and returns the
  run's ToolCatalog, which every worker receives with its set-up.
- Results go to ``RUN/trials/part-*.parquet``, written atomically by this process alone
  every few trials; a campaign killed at any moment (even ``kill -9``) loses at most the
  trials not yet written, and the same command finishes it: trials already in RUN are
  skipped, so every trial id ends up in exactly one row. Ctrl-C, SIGTERM or SIGHUP
  (signals.py) at any moment write the finished trials first, then end with one line
  (Interrupted: how many trials RUN holds, and to run the command again).
- With ``record``, each trial's per-step trajectory (sim/trajectory.py, 25 Hz) goes to
  ``RUN/trajectories/part-*.parquet``, written just before the trial rows of the same
  trials, so a trial row always has its trajectory; a rerun with ``record`` also
  records the trials already in RUN without one (re-simulated: the rows are equal).
- ``RUN/manifest.json`` (manifest.Manifest) records the format version, package version
  and config hash; a RUN holding a different experiment is refused, never mixed. The
  campaign holds RUN's writer's lock: a second collect on the same RUN is refused.
"""

from __future__ import annotations

import hashlib
import os
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from ..config import ExperimentConfig, check_limit, check_workers, flush_every
from ..core.errors import ConfigError, DatasetError, Interrupted, WriteError
from ..core.names import MANIPULATORS
from ..models.catalog import ToolCatalog
from ..sim.spec import TrialSpec
from ..sim.trajectory_table import recorded_trial_ids, trajectories_table
from ..storage.manifest import Manifest
from ..storage.rundir import RunDir
from ..storage.schema import NOT_ATTEMPTED, trials_table, write_part
from . import signals
from .executors import EXECUTORS

#: Results are flushed to a part file after this many trials or this many seconds
#: (ICUB_AFF_SIM_FLUSH_EVERY overrides the count, e.g. for tests of kill -9: config.flush_every).
FLUSH_EVERY = flush_every()
FLUSH_SECONDS = 20.0


def trial_seed(experiment_seed: int, trial_id: str) -> int:
    """A 63-bit seed from the experiment seed and the trial id (stable across machines)."""
    digest = hashlib.sha256(f"{experiment_seed}:{trial_id}".encode()).digest()
    return int.from_bytes(digest[:8], "little") >> 1


def campaign_manipulators(config: ExperimentConfig) -> tuple[str, ...]:
    """The listed manipulators, then the tools of the config's family (``<prefix>-NNN``)."""
    if config.tool_family is None:
        return config.campaign.manipulators
    from ..sim.tool_family import generate_family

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
                and (family_tool or MANIPULATORS[man].is_tool) else c.repetitions)
        for obj in c.objects:
            for action in c.actions:
                for rep in range(reps):
                    tid = f"{man}-{obj}-{action}-{rep:03d}"
                    specs.append(TrialSpec(tid, man, obj, action, rep, trial_seed(config.seed, tid)))
    return specs


# --- run directory --------------------------------------------------------------------


def manifest(config: ExperimentConfig) -> Manifest:
    from ..sim.trial import simulator_fingerprint

    return Manifest(kind="campaign", experiment=config.name, config_hash=config.digest(),
                    trials=len(trial_specs(config)), config=config.as_dict(),
                    simulator=simulator_fingerprint())


def _rundir(run: RunDir | Path) -> RunDir:
    return run if isinstance(run, RunDir) else RunDir(Path(run))


def prepare_run(run: RunDir | Path, config: ExperimentConfig) -> ToolCatalog:
    """Create RUN or check that it holds this very experiment; write the manifest and
    the tool family's models (RUN/assets/tools). Returns the run's catalog."""
    run = _rundir(run)
    run.claim(manifest(config), f"{config.name!r}")
    from ..sim.tool_family import prepare_family

    catalog = prepare_family(config.tool_family, run.root)
    if config.source and Path(config.source).is_file():
        run.write_config(Path(config.source))
    return catalog


def done_trial_ids(run: RunDir | Path) -> set[str]:
    return set(_rundir(run).trials().column("trial_id").to_pylist())


def _unrecorded(run: RunDir, done: set[str]) -> set[str]:
    """Trials in RUN that were attempted but have no trajectory there."""
    if not done:
        return set()
    table = run.trials()
    attempted = {t for t, s in zip(table.column("trial_id").to_pylist(),
                                   table.column("status").to_pylist(), strict=True)
                 if s not in NOT_ATTEMPTED}
    return attempted - recorded_trial_ids(run)


@dataclass
class CampaignSummary:
    total: int
    skipped: int  # already in RUN before this call
    ran: int
    counts: Counter
    seconds: float


def check_campaign_options(workers: int, executor: str = "local", limit: int | None = None) -> None:
    """Refuse a bad --workers, --executor or --limit (before a run is locked or written)."""
    if executor not in EXECUTORS:
        raise ConfigError(f"unknown executor {executor!r}; known: {', '.join(EXECUTORS)}")
    check_workers(workers)
    check_limit(limit)


def run_campaign(
    config: ExperimentConfig,
    run_dir: RunDir | Path,
    workers: int = 1,
    executor: str = "local",
    limit: int | None = None,
    progress: bool = True,
    record: bool = False,
) -> CampaignSummary:
    """Run every trial of ``config`` not yet in ``run_dir``; see the module docstring."""
    check_campaign_options(workers, executor, limit)
    run = _rundir(run_dir)
    with signals.said(lambda signum: interrupted(signum, config, run)), run.lock("collect"):
        return _run_campaign(config, run, workers, executor, limit, progress, record)


def interrupted(signum: int, config: ExperimentConfig, run: RunDir, what: str = "") -> Interrupted:
    """The stop's one line: the signal, ``what`` (the stage, said by reproduce), how many
    of the config's trials are in RUN (read from its files: what is saved), and how to
    resume."""
    ids = [s.trial_id for s in trial_specs(config)]
    try:
        have = len(done_trial_ids(run) & set(ids))
    except Exception:  # noqa: BLE001 (an unreadable part: said by the rerun, not here)
        saved = f"the trials finished are in {run.root}"
    else:
        saved = f"{have} of {len(ids)} trials are in {run.root}, {len(ids) - have} remaining"
    return Interrupted(f"interrupted by {signals.name(signum)}{what}: {saved}; run the same "
                       "command again to resume", 128 + int(signum))


def _run_campaign(config: ExperimentConfig, run: RunDir, workers: int, executor: str,
                  limit: int | None, progress: bool, record: bool) -> CampaignSummary:
    from ..core.progress import Progress

    catalog = prepare_run(run, config)
    specs = trial_specs(config)
    done = done_trial_ids(run)
    todo = [s for s in specs if s.trial_id not in done]
    if record:  # trials in RUN without a trajectory run again, for it alone
        unrecorded = _unrecorded(run, done)
        todo = [s for s in specs if s.trial_id not in done or s.trial_id in unrecorded]
    if limit is not None:
        todo = todo[:limit]
    counts: Counter = Counter()
    start = time.perf_counter()
    buffer: list[dict] = []
    last_flush = time.perf_counter()
    part_no = [len(run.trial_parts())]

    trajectories: dict[str, dict] = {}  # trial id -> its trajectory's columns
    written = [0]  # trial rows this call wrote
    refused: list[WriteError] = []  # a write the system refused: the campaign stops

    def write(rows: list[dict], tracks: dict[str, dict]) -> None:
        """``tracks`` as a trajectories part, first (a trial row in RUN always has its
        trajectory), then ``rows`` as a trials part; each emptied once written."""
        if tracks:
            stamp = f"{part_no[0]:05d}-{os.getpid()}-{time.time_ns()}"
            write_part(trajectories_table(list(tracks.values())), run.trajectories_part(stamp))
            tracks.clear()
            if not rows:
                part_no[0] += 1
        if rows:
            stamp = f"{part_no[0]:05d}-{os.getpid()}-{time.time_ns()}"
            run.write_trials_part(trials_table(sorted(rows, key=lambda r: r["trial_id"])), stamp)
            part_no[0] += 1
            written[0] += len(rows)
            rows.clear()

    def flush() -> None:
        with signals.shielded():  # a part written is a buffer cleared: no row twice or lost
            _flush()

    def _flush() -> None:
        if refused:  # what fitted is written; the rest is said when the campaign stops
            return
        run.check_lock()  # a lock file removed under us: stop before writing beside another
        try:
            write(buffer, trajectories)
        except WriteError as exc:  # a full disk, say: one part per trial, as many as fit
            refused.append(exc)
            for row in sorted(buffer, key=lambda r: r["trial_id"]):
                tid = row["trial_id"]
                track = {tid: trajectories.pop(tid)} if tid in trajectories else {}
                try:
                    write([row], track)
                except WriteError:
                    return
                buffer.remove(row)

    rerun = sum(s.trial_id in done for s in todo)  # run again to record them
    stored = ({r["trial_id"]: r for r in run.trials().to_pylist()} if rerun else {})
    differs: list[str] = []  # re-simulated trials that did not end where RUN says
    bar = Progress(len(specs), "collect", "trial", initial=len(done) - rerun, enabled=progress)
    execute = EXECUTORS[executor]
    n_workers = min(workers, max(1, len(todo)))
    rows = execute(todo, config.noise, n_workers, record=record, catalog=catalog,
                   physics=config.physics)
    try:
        for row in rows:
            signals.check()  # a stop whose exception a library swallowed ends here
            trajectory = row.pop("_trajectory", None)
            old = stored.get(row["trial_id"])
            if old is not None and (old["final_x"], old["final_y"]) != (row["final_x"], row["final_y"]):
                differs.append(f"{row['trial_id']} ends at ({row['final_x']!r}, {row['final_y']!r}), "
                               f"RUN says ({old['final_x']!r}, {old['final_y']!r})")
            elif trajectory is not None:
                trajectories[row["trial_id"]] = trajectory
            if row["trial_id"] not in done:
                buffer.append(row)
            counts[row["status"]] += 1
            bar.update(1, counts)
            if (max(len(buffer), len(trajectories)) >= FLUSH_EVERY
                    or time.perf_counter() - last_flush > FLUSH_SECONDS):
                flush()
                last_flush = time.perf_counter()
                if refused:
                    break
    finally:
        # whatever ended the loop (a stop, an error, the last trial), what we have is
        # written; a signal meanwhile is raised after it (run_campaign says what is saved)
        with signals.shielded():
            getattr(rows, "close", lambda: None)()  # stops the workers
            flush()
            bar.close()
    if refused:  # said in place of whatever else stopped the loop
        raise _refused(refused[0], len(done) + written[0], len(specs), len(buffer),
                       run.root) from None
    if differs:
        raise DatasetError(
            f"{len(differs)} trials of {run.root} simulated again for their trajectories ended "
            f"elsewhere than the run says (another simulator or package version?), their "
            f"trajectories were not written: {differs[0]}" + (" ..." if len(differs) > 1 else ""))
    return CampaignSummary(len(specs), len(done), len(todo), counts,
                           time.perf_counter() - start)


def _refused(exc: WriteError, saved: int, total: int, unsaved: int, root: Path) -> DatasetError:
    """The campaign's one line when the system refused a write: what is saved, what is
    not, and how to resume."""
    rerun = "run the same command again"
    resume = exc.hint if exc.hint.endswith(rerun) else f"{exc.hint}; then {rerun}"
    lost = (f", {unsaved} finished trial{'s' if unsaved > 1 else ''} could not be written"
            if unsaved else "")
    return DatasetError(f"cannot write {exc.path}: {exc.reason}; {saved} of {total} trials are "
                        f"saved in {root}{lost}: {resume} to resume")
