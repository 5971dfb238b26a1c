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
