"""The tables at rest: their column sets, and their Parquet files at a given path.

Owns the on-disk form of the views table (one row per rendered view: shape, view and
the 13 descriptors), the trials table and the affordance table's columns (trials x
views, the view augmentation of docs/reference.md section 5). It never sees a run:
tables.py reads and writes a run's tables through rundir.RunDir. A write goes to a
temporary name in the same folder and is then renamed, so a killed run never leaves
half a file.
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import StrEnum
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..core.errors import DatasetError
from ..core.io import atomic_write
from ..core.names import DESCRIPTORS, NETWORK_DESCRIPTORS

VIEW_COLUMNS: tuple[str, ...] = ("shape", "view", *DESCRIPTORS)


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


def read_views(path: Path) -> pa.Table:
    """Read a views table (Parquet), checking its columns."""
    return read_table(path, VIEW_COLUMNS, "views", unreadable="cannot read views table")


# --- trials -------------------------------------------------------------------------

class TrialStatus(StrEnum):
    """How a trial ended (the trials table's ``status``; its ``reason`` says why)."""

    OK = "ok"                    # acted; its effect is the object's displacement
    UNSAFE = "unsafe"            # its plan left the safety box: not run
    UNREACHABLE = "unreachable"  # the arm cannot reach its plan: not run
    UNSTABLE = "unstable"        # the physics misbehaved (a warning, a glitch, off the table)
    ERROR = "error"              # anything else that went wrong (a bug: please report it)


#: Statuses of trials that never acted (no effect, no trajectory).
NOT_ATTEMPTED: tuple[TrialStatus, ...] = (TrialStatus.UNSAFE, TrialStatus.UNREACHABLE)


def ok_mask(trials: pa.Table) -> np.ndarray:
    """Which rows of a trials table are ok trials (a boolean array)."""
    return np.asarray(trials.column("status").to_pylist(), dtype=object) == TrialStatus.OK.value


def ok_trials(trials: pa.Table) -> pa.Table:
    """The ok trials of a trials table: the only selection of the trials that learning,
    fidelity, figures and exports use."""
    return trials.filter(pa.array(ok_mask(trials)))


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
        ("reason", pa.string()),  # why, when status != ok; an ok trial: "" or a note (its shortened carry-through)
        *((c, pa.float64()) for c in ("init_x", "init_y", "final_x", "final_y", "dx", "dy")),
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


def write_part(table: pa.Table, path: Path) -> Path:
    """Write one part file of a table that grows by parts (trials, trajectories),
    atomically."""
    atomic_write(Path(path), lambda tmp: pq.write_table(table, tmp))
    return Path(path)


def read_table(path: Path, columns: Sequence[str], what: str, unreadable: str = "",
               damaged: str = "") -> pa.Table:
    """A Parquet table (or one part file of one); a file that cannot be read
    (``unreadable``, by default "corrupt <what> file"), or one without ``columns``, is
    refused with its name. ``damaged``: what to do with a file that is not Parquet (cut
    short by a crash, overwritten), said instead."""
    try:
        t = pq.read_table(path)
    except (OSError, pa.ArrowInvalid) as exc:
        raise unreadable_error(path, exc, unreadable or f"corrupt {what} file", damaged) from None
    missing = [c for c in columns if c not in t.column_names]
    if missing:
        article = "an" if what[0] in "aeiou" else "a"
        raise DatasetError(f"{path} is not {article} {what} table: it lacks columns {missing}")
    return t


def unreadable_error(path: Path, exc: Exception, unreadable: str, damaged: str = "") -> DatasetError:
    """The error for a Parquet file that cannot be read: an OS error as it is; a file that
    is not Parquet (cut short by a crash, overwritten) with ``damaged``, what to do."""
    if not damaged or (isinstance(exc, OSError) and exc.errno is not None):
        return DatasetError(f"{unreadable} {path}: {exc}")
    # Arrow's reason without the path it repeats: "Parquet magic bytes not found in footer"
    reason = str(exc).replace(f"'{path}'", "").replace(str(path), "")
    reason = reason.rsplit(": ", 1)[-1].split(". ")[0].strip().rstrip(".")
    return DatasetError(f"{path} is damaged (cut short, or not Parquet: {reason}): {damaged}")


def damaged_part(part: Path, what: str) -> str:
    """What to do with a damaged part file of a run's trials or trajectories."""
    if Path(part).name == "part-published.parquet":
        return "import the published folder again into a new --out (icub-aff-sim import-published)"
    return (f"move it out of {Path(part).parent} and run the same `icub-aff-sim collect` "
            f"again: its {what} will be run again")


def read_trial_parts(parts: Sequence[Path], extra: Sequence[pa.Table] = ()) -> pa.Table:
    """The trials table from part files (and tables already read), sorted by trial_id,
    one row per trial id. A corrupt or foreign part file is refused with its name (and,
    when it is not Parquet at all, what to do with it)."""
    tables = list(extra)
    for part in parts:
        t = read_table(part, TRIAL_COLUMNS, "trials", damaged=damaged_part(part, "trials"))
        tables.append(t.select(list(TRIAL_COLUMNS)).cast(TRIAL_SCHEMA))
    if not tables:
        return TRIAL_SCHEMA.empty_table()
    table = pa.concat_tables(tables).sort_by("trial_id")
    ids = table.column("trial_id").to_pylist()
    if len(set(ids)) != len(ids):
        # two collect processes on one RUN can both finish a trial: the rows are equal
        # (a trial depends on its seed alone), keep one
        keep, seen = [], set()
        for i, tid in enumerate(ids):
            if tid not in seen:
                seen.add(tid)
                keep.append(i)
        table = table.take(keep)
    return table


# --- affordances ---------------------------------------------------------------------

#: Optional column of a views table: which published file a view came from ("hand" or
#: "tool"); "" or absent = usable with every manipulator. Only an object whose views
#: differ between the published hand and tool files needs it (see published.py).
VIEW_SET_COLUMN = "view_set"

AFFORDANCE_H_COLUMNS: tuple[str, ...] = tuple(f"H_{d}" for d in NETWORK_DESCRIPTORS)
AFFORDANCE_O_COLUMNS: tuple[str, ...] = tuple(f"O_{d}" for d in NETWORK_DESCRIPTORS)

#: Columns of the affordance table (RUN/affordances.parquet), one row per
#: (trial, manipulator view, object view): H(12) O(12) A dx dy of docs/reference.md section 5,
#: plus where each row came from. Effects [m], with the optional uniform noise added.
AFFORDANCE_SCHEMA = pa.schema(
    [(c, pa.float64()) for c in (*AFFORDANCE_H_COLUMNS, *AFFORDANCE_O_COLUMNS)]
    + [(c, pa.string()) for c in ("manipulator", "object", "action", "trial_id")]
    + [(c, pa.int32()) for c in ("manipulator_view", "object_view")]
    + [(c, pa.float64()) for c in ("dx", "dy")]
)
AFFORDANCE_COLUMNS: tuple[str, ...] = tuple(AFFORDANCE_SCHEMA.names)


