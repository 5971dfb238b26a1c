"""The tables at rest: Parquet and CSV, written atomically.

Owns the on-disk form of the views table (one row per rendered view: shape, view and
the 13 descriptors). A write goes to a temporary name in the same folder and is then
renamed, so a killed run never leaves half a file.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from .errors import DatasetError
from .vocabulary import DESCRIPTORS

VIEW_COLUMNS: tuple[str, ...] = ("shape", "view", *DESCRIPTORS)


def _atomic(path: Path, write) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename."""
    _atomic(Path(path), lambda tmp: Path(tmp).write_bytes(data))


def views_table(rows: Sequence[dict]) -> pa.Table:
    """The views table from rows holding ``shape``, ``view`` and the 13 descriptors."""
    missing = [c for c in VIEW_COLUMNS if rows and c not in rows[0]]
    if missing:
        raise DatasetError(f"view rows lack columns {missing}")
    columns = {
        "shape": pa.array([r["shape"] for r in rows], pa.string()),
        "view": pa.array([int(r["view"]) for r in rows], pa.int32()),
    }
    for name in DESCRIPTORS:
        columns[name] = pa.array([float(r[name]) for r in rows], pa.float64())
    return pa.table(columns)


def write_views(table: pa.Table, out_dir: Path) -> tuple[Path, Path]:
    """Write ``views.parquet`` and ``views.csv`` into ``out_dir``."""
    out_dir = Path(out_dir)
    parquet, csv = out_dir / "views.parquet", out_dir / "views.csv"
    _atomic(parquet, lambda tmp: pq.write_table(table, tmp))
    _atomic(csv, lambda tmp: pacsv.write_csv(table, tmp))
    return parquet, csv


def read_views(path: Path) -> pa.Table:
    """Read a views table (Parquet), checking its columns."""
    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowInvalid) as exc:
        raise DatasetError(f"cannot read views table {path}: {exc}") from None
    missing = [c for c in VIEW_COLUMNS if c not in table.column_names]
    if missing:
        raise DatasetError(f"{path} is not a views table: it lacks columns {missing}")
    return table


# --- trials -------------------------------------------------------------------------

#: Columns of the trials table, one row per trial (RUN/trials/part-*.parquet).
#: Positions and effects in the iCub root frame [m]; yaw [rad]; duration [s] simulated.
TRIAL_SCHEMA = pa.schema(
    [
        ("trial_id", pa.string()),
        ("manipulator", pa.string()),
        ("object", pa.string()),
        ("action", pa.string()),
        ("repetition", pa.int32()),
        ("seed", pa.int64()),
        ("status", pa.string()),  # ok, unsafe, unreachable, unstable, error
        ("reason", pa.string()),  # why, when status != ok ("" otherwise)
        ("init_x", pa.float64()),
        ("init_y", pa.float64()),
        ("final_x", pa.float64()),
        ("final_y", pa.float64()),
        ("dx", pa.float64()),
        ("dy", pa.float64()),
        ("touched", pa.bool_()),
        ("object_yaw", pa.float64()),
        ("friction", pa.float64()),
        ("mass", pa.float64()),
        ("sim_time", pa.float64()),
    ]
)
TRIAL_COLUMNS: tuple[str, ...] = tuple(TRIAL_SCHEMA.names)


def trials_table(rows: Sequence[dict]) -> pa.Table:
    """The trials table from rows keyed by TRIAL_COLUMNS."""
    try:
        return pa.Table.from_pylist(list(rows), schema=TRIAL_SCHEMA)
    except (pa.ArrowInvalid, pa.ArrowTypeError, KeyError) as exc:
        raise DatasetError(f"trial rows do not fit the trials table: {exc}") from None


def write_trials_part(table: pa.Table, path: Path) -> Path:
    """Write one part file of the trials table, atomically."""
    _atomic(Path(path), lambda tmp: pq.write_table(table, tmp))
    return Path(path)


def read_trials(run_dir: Path) -> pa.Table:
    """All trial rows of a run (RUN/trials/part-*.parquet), sorted by trial_id.

    A corrupt or foreign part file is refused with its name.
    """
    parts = sorted((Path(run_dir) / "trials").glob("part-*.parquet"))
    tables = []
    for part in parts:
        try:
            t = pq.read_table(part)
        except (OSError, pa.ArrowInvalid) as exc:
            raise DatasetError(f"corrupt trials file {part}: {exc}") from None
        missing = [c for c in TRIAL_COLUMNS if c not in t.column_names]
        if missing:
            raise DatasetError(f"{part} is not a trials table: it lacks columns {missing}")
        tables.append(t.select(list(TRIAL_COLUMNS)).cast(TRIAL_SCHEMA))
    if not tables:
        return TRIAL_SCHEMA.empty_table()
    table = pa.concat_tables(tables)
    return table.sort_by("trial_id")
