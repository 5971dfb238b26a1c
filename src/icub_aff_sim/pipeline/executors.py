"""Executors: where a campaign's trials run (the driver and local worker processes, or Ray).

- ``local``: the driver and N - 1 worker processes started with *spawn* (each makes its
  own MuJoCo and EGL state); the trials go out in batches of one scene, so a worker
  compiles a scene once.
- ``ray``: the same trials as batches on Ray actors (optional extra), surviving lost
  actors and nodes.
- Every worker is set up with the run's noise, physics and ToolCatalog, passed to it explicitly
  (init_worker), and computes with one BLAS thread; an executor yields the trials' rows
  in the order they finish, which changes no row (campaign.py: seeds come from ids).
"""

from __future__ import annotations

import os
import queue
import signal
import time
from collections import Counter, deque
from collections.abc import Callable, Iterable, Iterator

from ..config import NoiseConfig, PhysicsConfig, env_number
from ..core.errors import ConfigError, SimulationError
from ..models.catalog import ToolCatalog
from ..sim.spec import TrialSpec
from ..sim.trial import TrialRunner
from . import signals

# A worker process's own runner, set once by its pool's initializer (init_worker): the
# tasks a pool hands out are plain functions, so they find it here.
_RUNNER: TrialRunner | None = None
_RECORD = False


def init_worker(noise: NoiseConfig, record: bool = False,
                 catalog: ToolCatalog | None = None, physics: PhysicsConfig | None = None) -> None:
    """Per worker: one TrialRunner, and one BLAS/OpenMP thread.

    Each worker is one core's worth of work: BLAS threads would oversubscribe the
    cores, and a thread count that differed between runs could change the rounding of
    the IK's linear algebra, and with it the trials.
    """
    global _RUNNER, _RECORD
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    _RUNNER = TrialRunner(noise, catalog, physics)  # the run's manipulators, its generated tools too
    _RECORD = record


def init_pool_worker(noise: NoiseConfig, record: bool = False,
                      catalog: ToolCatalog | None = None,
                      physics: PhysicsConfig | None = None) -> None:
    """A worker process: Ctrl-C is the driver's to handle (it stops the pool), and
    SIGTERM ends the worker quietly (the default action, no traceback), as SIGHUP does
    unless the driver was started ignoring it (nohup: then the worker ignores it too)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    init_worker(noise, record, catalog, physics)


def _run_one(spec: TrialSpec) -> dict:
    """The trial's row; when recording, with its trajectory's columns under "_trajectory"."""
    assert _RUNNER is not None
    if not _RECORD:
        return _RUNNER.run(spec).row()
    from ..sim.trajectory import TrajectoryRecorder

    recorder = TrajectoryRecorder(spec.trial_id)
    row = _RUNNER.run(spec, observer=recorder).row()
    row["_trajectory"] = recorder.columns()
    return row


#: Trials of one scene handed to a local worker at once: the paper design's 40 trials of a
#: scene (4 actions x 10) go to one worker, which builds the scene once (0.3 s of PyMJCF and
#: MuJoCo's compiler). With 20, each worker built most scenes, and the paper campaign on 2
#: workers took 8 % longer (docs/physics-cost.md).
SCENE_BATCH = 40


def scene_batches(specs: list[TrialSpec], size: int = SCENE_BATCH) -> list[list[TrialSpec]]:
    """The specs grouped by scene (manipulator, object), in their order, in batches of at
    most ``size``."""
    groups: dict[tuple[str, str], list[TrialSpec]] = {}
    for s in specs:
        groups.setdefault((s.manipulator, s.object), []).append(s)
    return [g[i : i + size] for g in groups.values() for i in range(0, len(g), size)]


#: The campaign's final batches are split into batches of this many trials, so that the
#: one to finish at the end leaves the other workers idle for a few trials only.
TAIL_BATCH = 4


def balanced_batches(specs: list[TrialSpec], workers: int) -> list[list[TrialSpec]]:
    """scene_batches() with the last ``2 x workers`` of them split into TAIL_BATCH trials:
    most scenes stay on one worker (each worker builds a scene once, 0.5 s or more), and
    the campaign's tail is shared (with whole scene batches to the end, the worker still
    on the final one would leave the others idle for up to SCENE_BATCH trials)."""
    batches = scene_batches(specs)
    cut = max(0, len(batches) - 2 * workers)
    tail = [b[i : i + TAIL_BATCH] for b in batches[cut:] for i in range(0, len(b), TAIL_BATCH)]
    return batches[:cut] + tail


def _run_batch(specs: list[TrialSpec]) -> list[dict]:
    return [_run_one(s) for s in specs]


def run_local(specs: list[TrialSpec], noise: NoiseConfig, workers: int,
           record: bool = False, catalog: ToolCatalog | None = None,
           physics: PhysicsConfig | None = None) -> Iterator[dict]:
    """The trials' rows, in the order they finish, from ``workers`` local workers.

    The driver is one of them: it runs scene batches itself between collecting the
    others', so with N workers it starts N - 1 processes (*spawn*), and works while they
    import and start (1-2 s each, time in which a pool of N would leave the driver idle).
    All take the next batch from the same queue (balanced_batches); each pool process
    has at most two batches handed to it, so the tail stays shared.
    """
    init_worker(noise, record, catalog, physics)  # the driver's own runner
    if workers == 1:
        for spec in specs:
            yield _run_one(spec)
        return
    batches = deque(balanced_batches(specs, workers))
    finished: queue.SimpleQueue = queue.SimpleQueue()  # rows, or a worker's exception
    in_flight = 0
    pool = signals.spawn_pool(workers - 1, init_pool_worker, (noise, record, catalog, physics))
    with pool:
        signals.check()  # a stop while it started: the pool is stopped as it unwinds

        def hand_out() -> None:
            nonlocal in_flight
            while batches and in_flight < 2 * (workers - 1):
                pool.apply_async(_run_batch, (batches.popleft(),),
                                 callback=finished.put, error_callback=finished.put)
                in_flight += 1

        hand_out()
        mine: deque[TrialSpec] = deque()
        while mine or batches or in_flight:
            idle = not (mine or batches)
            try:  # the others' rows first; when there is nothing left to run, wait for them
                done = finished.get(timeout=0.5) if idle else finished.get_nowait()
            except queue.Empty:
                done = None
            if done is not None:
                in_flight -= 1
                if isinstance(done, BaseException):
                    raise done
                yield from done
                hand_out()
            elif not idle:
                if not mine:
                    mine.extend(batches.popleft())
                yield _run_one(mine.popleft())


#: Trials per Ray task: what a lost actor costs at most (its in-flight batch).
RAY_BATCH = 4
#: A batch lost this many times (its actor died each time) stops the campaign.
RAY_MAX_ATTEMPTS = 4
#: Seconds without any live actor (all lost, none could be placed) before giving up.
RAY_NO_WORKER_SECONDS = env_number("ICUB_AFF_SIM_RAY_NO_WORKER_SECONDS", 300.0, float, 86_400)


def run_ray(specs: list[TrialSpec], noise: NoiseConfig, workers: int,
         record: bool = False, catalog: ToolCatalog | None = None,
         physics: PhysicsConfig | None = None) -> Iterator[dict]:
    """Trials as batches on ``workers`` Ray actors, surviving lost actors and nodes.

    A batch's rows are yielded only when the whole batch came back, so an actor that
    dies (its node removed, its process killed) costs only its in-flight batch: the
    batch goes back to the queue for another actor, and a replacement actor is asked
    for, which Ray places when a node has a free CPU. Work is given only to actors that
    answered, so a replacement that cannot be placed holds nothing up.
    """
    try:
        import ray
        from ray.exceptions import (
            ActorUnschedulableError,
            NodeDiedError,
            ObjectLostError,
            OwnerDiedError,
            RayActorError,
            WorkerCrashedError,
        )
    except ImportError:
        raise ConfigError(
            "--executor ray needs Ray: pip install -e '.[ray]' (or pip install ray)"
        ) from None
    lost_errors = (RayActorError, WorkerCrashedError, NodeDiedError, ObjectLostError,
                   OwnerDiedError, ActorUnschedulableError)
    started = False
    if not ray.is_initialized():
        address = os.environ.get("RAY_ADDRESS")
        if address:
            ray.init(address=address, log_to_driver=False)
        else:  # "local": a fresh instance, never a cluster left over in /tmp/ray
            ray.init(address="local", num_cpus=workers, include_dashboard=False, log_to_driver=False)
        started = True

    @ray.remote(num_cpus=1, max_restarts=0)
    class Worker:
        def __init__(self, noise, record, catalog, physics):
            init_worker(noise, record, catalog, physics)  # Ray handles its workers' signals

        def ready(self):
            from ..core.numerics import status

            return status().identity()

        def run(self, batch):
            return [_run_one(s) for s in batch]

    queue = [specs[i : i + RAY_BATCH] for i in range(0, len(specs), RAY_BATCH)]
    attempts: Counter = Counter()
    starting: dict = {}  # ready() ref -> actor
    busy: dict = {}  # run() ref -> (actor, batch)
    idle: list = []
    last_alive = time.monotonic()

    from ..core.numerics import pinned_variables, status

    # Ray starts its worker processes with these variables, so they compute with the
    # driver's numerics; a node whose numerics still differ (another CPU architecture, a
    # libc) is refused below rather than mixed into the run.
    numerics = status().identity()
    options = {"runtime_env": {"env_vars": pinned_variables()}} if status().pinned else {}

    def start_actor() -> None:
        actor = Worker.options(**options).remote(noise, record, catalog, physics)
        starting[actor.ready.remote()] = actor

    def kill(actor) -> None:
        try:
            ray.kill(actor, no_restart=True)
        except Exception:  # noqa: BLE001 (already gone with its node)
            pass

    def lose(actor, batch=None) -> None:
        if actor is not None:
            kill(actor)
        if batch is not None:
            attempts[batch[0].trial_id] += 1
            if attempts[batch[0].trial_id] >= RAY_MAX_ATTEMPTS:
                raise ConfigError(f"Ray lost the batch starting at {batch[0].trial_id} "
                                  f"{RAY_MAX_ATTEMPTS} times (its actor died each time); the "
                                  "trials done so far are saved: rerun to resume")
            queue.insert(0, batch)
        if len(starting) + len(busy) + len(idle) < workers:
            start_actor()

    try:
        for _ in range(min(workers, len(queue))):
            start_actor()
        while queue or busy:
            while idle and queue:
                actor = idle.pop()
                batch = queue.pop(0)
                busy[actor.run.remote(batch)] = (actor, batch)
            if busy or idle:
                last_alive = time.monotonic()
            elif time.monotonic() - last_alive > RAY_NO_WORKER_SECONDS:
                raise ConfigError(f"no Ray worker for {RAY_NO_WORKER_SECONDS:.0f} s (every actor "
                                  "lost, none could be placed); the trials done so far are saved: "
                                  "rerun to resume")
            refs = list(busy) + list(starting)
            if not refs:
                start_actor()  # every actor lost: ask again
                continue
            ready, _ = ray.wait(refs, num_returns=1, timeout=1.0)
            for ref in ready:
                if ref in starting:
                    actor = starting.pop(ref)
                    try:
                        theirs = ray.get(ref)
                    except lost_errors:
                        lose(None)  # never came up: ask for another
                        continue
                    if theirs != numerics:
                        raise SimulationError(
                            f"a Ray worker computes with other numerics ({theirs}) than this "
                            f"driver ({numerics}): its trials would differ in the last bits; "
                            "run the campaign on nodes of one architecture and libc")
                    idle.append(actor)
                    continue
                actor, batch = busy.pop(ref)
                try:
                    rows = ray.get(ref)
                except lost_errors:
                    lose(actor, batch)
                    continue
                idle.append(actor)
                yield from rows
    finally:
        for actor in idle + [a for a, _ in busy.values()] + list(starting.values()):
            kill(actor)
        if started:
            ray.shutdown()


EXECUTORS: dict[str, Callable[[list[TrialSpec], NoiseConfig, int], Iterable[dict]]] = {
    "local": run_local,
    "ray": run_ray,
}



__all__ = ["EXECUTORS", "RAY_BATCH", "RAY_MAX_ATTEMPTS", "RAY_NO_WORKER_SECONDS", "SCENE_BATCH",
           "TAIL_BATCH", "balanced_batches", "init_pool_worker", "init_worker", "run_local",
           "run_ray", "scene_batches"]
