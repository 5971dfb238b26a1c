"""The noise probe of a golden file: how much each trial of a campaign run amplifies
numerical noise (learning/golden.py says how `regress` uses it).

Every ok trial is simulated again with its object nudged by golden.PROBE_NUDGE, as the
last bits of another CPU's kernels would place it; workers are set up as a campaign's.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..config import config_from_table
from ..learning.golden import PROBE_NUDGE, ok_trial_effects
from ..models.catalog import ToolCatalog
from ..sim.noise import TrialNoise, draw_noise
from ..sim.trial import TrialRunner
from ..storage.rundir import as_run
from . import signals
from .campaign import trial_specs
from .executors import init_pool_worker, init_worker, scene_batches

_PROBE: TrialRunner | None = None  # this process's runner (pool tasks are plain functions)


def _probe_worker(noise, catalog: ToolCatalog, pool: bool = False, physics=None) -> None:
    """One process's runner, set up as a campaign's worker (one BLAS thread, the run's
    tool family; in a pool process, the driver's signals)."""
    global _PROBE
    (init_pool_worker if pool else init_worker)(noise, False, catalog, physics)
    _PROBE = TrialRunner(noise, catalog, physics)


def nudged(drawn: TrialNoise) -> TrialNoise:
    """A trial's drawn noise with its object placed PROBE_NUDGE further in x and nearer
    in y: where the last bits of another CPU's kernels would place it."""
    return dataclasses.replace(drawn, x=drawn.x + PROBE_NUDGE, y=drawn.y - PROBE_NUDGE)


def _probe_batch(specs) -> list[tuple[str, str, float, float]]:
    """Each trial run (TrialRunner.run, MuJoCo's warnings and all) with its object
    :func:`nudged`."""
    assert _PROBE is not None
    out = []
    for spec in specs:
        row = _PROBE.run(spec, drawn=nudged(draw_noise(spec, _PROBE.noise, _PROBE.catalog))).row()
        out.append((spec.trial_id, row["status"], row["dx"], row["dy"]))
    return out


def noise_probe(run_dir: Path, workers: int = 1, progress=None) -> dict[str, float] | None:
    """How much each ok trial of a campaign run amplifies numerical noise: the largest
    change of its dx, dy [m] when simulated again with its object nudged by PROBE_NUDGE
    (inf where the nudged trial is no longer ok). None for a run that is not a campaign
    (an import has no simulation). ``progress(done, total)`` is called per batch."""
    run = as_run(run_dir)
    manifest = run.manifest()
    if manifest is None or manifest.kind != "campaign" or not manifest.config:
        return None
    config = config_from_table(manifest.config, f"{run.root}/manifest.json")
    cols, values, _ = ok_trial_effects(run)
    ok = dict(zip(cols["trial_id"], values[:, 2:], strict=True))
    specs = [s for s in trial_specs(config) if s.trial_id in ok]
    batches = scene_batches(specs, size=10)
    catalog = ToolCatalog.of_run(run)
    out: dict[str, float] = {}

    def take(rows) -> None:
        for tid, status, dx, dy in rows:
            moved = np.abs(np.asarray([dx, dy]) - ok[tid]).max() if status == "ok" else np.inf
            out[tid] = float(moved)
        if progress is not None:
            progress(len(out), len(specs))

    if progress is not None:
        progress(0, len(specs))
    if workers <= 1:
        _probe_worker(config.noise, catalog, physics=config.physics)
        for batch in batches:
            take(_probe_batch(batch))
        return out
    with signals.spawn_pool(workers, _probe_worker,
                            (config.noise, catalog, True, config.physics)) as pool:
        signals.check()  # a stop while it started: the pool is stopped as it unwinds
        for rows in pool.imap_unordered(_probe_batch, batches):
            take(rows)
    return out


__all__ = ["noise_probe", "nudged"]
