"""The trajectories table at rest (RUN/trajectories/part-*.parquet): its columns, which
name the sampled joints (trajectory.py samples them), and a run's part files.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..core.errors import DatasetError
from ..models.postures import ARM_JOINTS, TORSO_JOINTS
from ..storage.rundir import RunDir, as_run
from ..storage.schema import damaged_part, read_table, unreadable_error

#: What a damaged trajectories part holds, for the message saying what to do with it.
_TRAJECTORIES = "trials (with --record)"


def _trajectory_schema() -> pa.Schema:
    pose = ("x", "y", "z", "qw", "qx", "qy", "qz")
    return pa.schema(
        [("trial_id", pa.string()), ("step", pa.int32()), ("time", pa.float64()),
         ("phase", pa.string())]
        + [(f"q_{j}", pa.float64()) for j in TORSO_JOINTS + ARM_JOINTS]
        + [(f"effector_{c}", pa.float64()) for c in pose]
        + [(f"object_{c}", pa.float64()) for c in pose]
        + [("contact", pa.bool_())]
    )


#: Columns of the trajectories table (RUN/trajectories/part-*.parquet), one row per
#: control period (25 Hz of simulated time) of a trial: time [s], phase (settle, approach,
#: pause, roll, return), torso and arm joint angles [rad], the effector's and the object's
#: pose (position [m] and unit quaternion w, x, y, z, root frame), and whether the hand or
#: tool touches the object. A trial not attempted (unsafe, unreachable) has no rows.
TRAJECTORY_SCHEMA = _trajectory_schema()
TRAJECTORY_COLUMNS: tuple[str, ...] = tuple(TRAJECTORY_SCHEMA.names)


def trajectories_table(columns: Sequence[dict]) -> pa.Table:
    """One table from the columns ({name: list}) of several trials' trajectories."""
    merged = {c: [] for c in TRAJECTORY_COLUMNS}
    try:
        for cols in columns:
            for c in TRAJECTORY_COLUMNS:
                merged[c].extend(cols[c])
        return pa.table(merged, schema=TRAJECTORY_SCHEMA)
    except (pa.ArrowInvalid, pa.ArrowTypeError, KeyError) as exc:
        raise DatasetError(f"trajectory samples do not fit the trajectories table: {exc}") from None


def read_trajectories(run_dir: Path | RunDir, trial_ids: Sequence[str] | None = None) -> pa.Table:
    """All trajectories of a run (RUN/trajectories/part-*.parquet), by trial id then step.

    A trial recorded twice (a campaign killed between writing its trajectory and its
    trial row is finished by running the trial again: the samples are equal) keeps the
    samples of the first part file. ``trial_ids`` keeps only those trials.
    """
    parts = as_run(run_dir).trajectory_parts()
    tables, seen = [], set()
    for part in parts:
        t = read_table(part, TRAJECTORY_COLUMNS, "trajectories",
                       damaged=damaged_part(part, _TRAJECTORIES))
        ids = np.asarray(t.column("trial_id").to_pylist(), dtype=object)
        new = set(ids.tolist()) - seen
        wanted = new if trial_ids is None else new & set(trial_ids)
        keep = np.isin(ids, list(wanted)) if wanted else np.zeros(len(ids), bool)
        seen |= new
        if keep.any():
            tables.append(t.filter(pa.array(keep)).select(list(TRAJECTORY_COLUMNS))
                          .cast(TRAJECTORY_SCHEMA))
    if not tables:
        return TRAJECTORY_SCHEMA.empty_table()
    return pa.concat_tables(tables).sort_by([("trial_id", "ascending"), ("step", "ascending")])


def recorded_trial_ids(run_dir: Path | RunDir) -> set[str]:
    """Trial ids with a trajectory in RUN (only the trial_id column is read)."""
    ids: set[str] = set()
    for part in as_run(run_dir).trajectory_parts():
        try:
            ids |= set(pq.read_table(part, columns=["trial_id"]).column("trial_id").to_pylist())
        except (OSError, pa.ArrowInvalid) as exc:
            raise unreadable_error(part, exc, "corrupt trajectories file",
                                   damaged_part(part, _TRAJECTORIES)) from None
    return ids


__all__ = ["TRAJECTORY_COLUMNS", "TRAJECTORY_SCHEMA", "read_trajectories", "recorded_trial_ids",
           "trajectories_table"]
