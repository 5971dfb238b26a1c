"""A run's tables, read and written through its layout (rundir.RunDir).

schema.py knows the tables' columns and their files at a given path; this module knows
where each table lives in a run (or in a views folder), so callers name a run and not
its files.
"""

from __future__ import annotations

from pathlib import Path

import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from ..core.io import atomic_write
from .rundir import RunDir, ViewsDir, as_run
from .schema import AFFORDANCE_COLUMNS, AFFORDANCE_SCHEMA, read_table


def write_views(table: pa.Table, out_dir: Path | ViewsDir) -> tuple[Path, Path]:
    """Write ``views.parquet`` and ``views.csv`` into ``out_dir`` (a folder or a
    rundir.ViewsDir)."""
    views = out_dir if isinstance(out_dir, ViewsDir) else ViewsDir(Path(out_dir))
    parquet, csv = views.table, views.csv
    atomic_write(parquet, lambda tmp: pq.write_table(table, tmp))
    atomic_write(csv, lambda tmp: pacsv.write_csv(table, tmp))
    return parquet, csv


def read_trials(run_dir: Path | RunDir) -> pa.Table:
    """All trial rows of a run (RUN/trials/part-*.parquet), sorted by trial_id.

    A corrupt or foreign part file is refused with its name. Prefer
    ``RunDir(run).trials()``, which owns the layout and reads the table once.
    """
    return as_run(run_dir).trials()


def write_affordances(table: pa.Table, run_dir: Path | RunDir,
                      metadata: dict[str, str] | None = None) -> Path:
    """Write RUN/affordances.parquet atomically; ``metadata`` goes into the Parquet schema
    (how the table was made: noise, seed, a fingerprint of the trials and views)."""
    run = as_run(run_dir)
    path = run.writable(run.affordances)
    if metadata:
        table = table.replace_schema_metadata({k: str(v) for k, v in metadata.items()})
    atomic_write(path, lambda tmp: pq.write_table(table, tmp))
    return path


def read_affordances(run_dir: Path | RunDir) -> tuple[pa.Table, dict[str, str]]:
    """RUN/affordances.parquet and its metadata; a foreign or corrupt file is refused."""
    path = as_run(run_dir).affordances
    table = read_table(path, AFFORDANCE_COLUMNS, "affordance", "cannot read affordance table")
    meta = {k.decode(): v.decode() for k, v in (table.schema.metadata or {}).items()
            if not k.startswith(b"ARROW:")}
    return table.select(list(AFFORDANCE_COLUMNS)).cast(AFFORDANCE_SCHEMA), meta


__all__ = ["read_affordances", "read_trials", "write_affordances", "write_views"]
