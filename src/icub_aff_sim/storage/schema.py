"""The tables at rest: Parquet and CSV, written atomically.

Owns the on-disk form of the views table (one row per rendered view: shape, view and
the 13 descriptors), the trials table and the affordance table (trials x views, the
view augmentation of docs/reference.md section 5). A write goes to a temporary name in the same folder and is then
renamed, so a killed run never leaves half a file.
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import StrEnum
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from ..core.errors import DatasetError
from ..core.io import atomic_write as _atomic
from ..core.io import atomic_write_bytes, atomic_write_json  # noqa: F401 (their old home)
from ..core.names import DESCRIPTORS, MANIPULATORS, NETWORK_DESCRIPTORS, lookup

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


def write_views(table: pa.Table, out_dir) -> tuple[Path, Path]:
    """Write ``views.parquet`` and ``views.csv`` into ``out_dir`` (a folder or a
    rundir.ViewsDir)."""
    from .rundir import ViewsDir

    views = out_dir if isinstance(out_dir, ViewsDir) else ViewsDir(Path(out_dir))
    parquet, csv = views.table, views.csv
    _atomic(parquet, lambda tmp: pq.write_table(table, tmp))
    _atomic(csv, lambda tmp: pacsv.write_csv(table, tmp))
    return parquet, csv


def read_views(path: Path) -> pa.Table:
    """Read a views table (Parquet), checking its columns."""
    return _read_table(path, VIEW_COLUMNS, "views", unreadable="cannot read views table")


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


def write_trials_part(table: pa.Table, path: Path) -> Path:
    """Write one part file of the trials table, atomically."""
    _atomic(Path(path), lambda tmp: pq.write_table(table, tmp))
    return Path(path)


def read_trials(run_dir: Path) -> pa.Table:
    """All trial rows of a run (RUN/trials/part-*.parquet), sorted by trial_id.

    A corrupt or foreign part file is refused with its name. Prefer
    ``RunDir(run).trials()``, which owns the layout and reads the table once.
    """
    from .rundir import as_run

    return as_run(run_dir).trials()


def _read_table(path: Path, columns: Sequence[str], what: str, unreadable: str = "",
                damaged: str = "") -> pa.Table:
    """A Parquet table (or one part file of one); a file that cannot be read
    (``unreadable``, by default "corrupt <what> file"), or one without ``columns``, is
    refused with its name. ``damaged``: what to do with a file that is not Parquet (cut
    short by a crash, overwritten), said instead."""
    try:
        t = pq.read_table(path)
    except (OSError, pa.ArrowInvalid) as exc:
        raise _unreadable(path, exc, unreadable or f"corrupt {what} file", damaged) from None
    missing = [c for c in columns if c not in t.column_names]
    if missing:
        article = "an" if what[0] in "aeiou" else "a"
        raise DatasetError(f"{path} is not {article} {what} table: it lacks columns {missing}")
    return t


def _unreadable(path: Path, exc: Exception, unreadable: str, damaged: str = "") -> DatasetError:
    """The error for a Parquet file that cannot be read: an OS error as it is; a file that
    is not Parquet (cut short by a crash, overwritten) with ``damaged``, what to do."""
    if not damaged or (isinstance(exc, OSError) and exc.errno is not None):
        return DatasetError(f"{unreadable} {path}: {exc}")
    # Arrow's reason without the path it repeats: "Parquet magic bytes not found in footer"
    reason = str(exc).replace(f"'{path}'", "").replace(str(path), "")
    reason = reason.rsplit(": ", 1)[-1].split(". ")[0].strip().rstrip(".")
    return DatasetError(f"{path} is damaged (cut short, or not Parquet: {reason}): {damaged}")


def _damaged_part(part: Path, what: str) -> str:
    """What to do with a damaged part file of a run's trials or trajectories."""
    if Path(part).name == "part-published.parquet":
        return "import the published folder again into a new --out (icub-aff-sim import-published)"
    return (f"move it out of {Path(part).parent} and run the same `icub-aff-sim collect` "
            f"again: its {what} will be run again")


_TRAJECTORIES = "trials (with --record)"


def read_trial_parts(parts: Sequence[Path], extra: Sequence[pa.Table] = ()) -> pa.Table:
    """The trials table from part files (and tables already read), sorted by trial_id,
    one row per trial id. A corrupt or foreign part file is refused with its name (and,
    when it is not Parquet at all, what to do with it)."""
    tables = list(extra)
    for part in parts:
        t = _read_table(part, TRIAL_COLUMNS, "trials", damaged=_damaged_part(part, "trials"))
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
AFFORDANCES_FILE = "affordances.parquet"  # RunDir.affordances; kept for evaluation.py


def shape_views(views: pa.Table, shape: str, view_set: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The views of one shape: (view ids (n,), the 12 network descriptors (n, 12)), by view id.

    ``view_set`` ("hand" or "tool") keeps only the views usable with that kind of
    manipulator when the table has a VIEW_SET_COLUMN; None keeps every view.
    """
    shapes = np.asarray(views.column("shape").to_pylist(), dtype=object)
    keep = shapes == shape
    if view_set is not None and VIEW_SET_COLUMN in views.column_names:
        sets = np.asarray(views.column(VIEW_SET_COLUMN).to_pylist(), dtype=object)
        keep &= (sets == "") | (sets == view_set)
    ids = np.asarray(views.column("view").to_numpy(zero_copy_only=False), dtype=np.int64)[keep]
    values = np.zeros((len(ids), len(NETWORK_DESCRIPTORS)))
    for j, d in enumerate(NETWORK_DESCRIPTORS):
        values[:, j] = views.column(d).to_numpy(zero_copy_only=False)[keep]
    order = np.argsort(ids, kind="stable")
    return ids[order], values[order]


def expand_affordances(
    trials: pa.Table, views: pa.Table, effect_noise: float = 0.0, seed: int = 0
) -> pa.Table:
    """The affordance table: every ok trial x every view of its manipulator x every view
    of its object (docs/reference.md section 5), in trial order, then manipulator view, then
    object view.

    ``effect_noise`` [m]: half-width of the uniform noise added to each effect component
    of each expanded row (the paper used 0.02 for hand data, 0 for tool data), drawn
    from ``numpy.random.default_rng(seed)`` in row order, so the table is deterministic.
    A trial whose manipulator or object has no view is refused (DatasetError).
    """
    if not (effect_noise >= 0.0 and np.isfinite(effect_noise)):
        raise DatasetError(f"effect noise must be a finite number >= 0 [m], got {effect_noise}")
    ok = ok_trials(trials)
    cache: dict[tuple[str, str | None], tuple[np.ndarray, np.ndarray]] = {}

    def views_of(shape: str, view_set: str | None):
        key = (shape, view_set)
        if key not in cache:
            cache[key] = shape_views(views, shape, view_set)
            if len(cache[key][0]) == 0:
                raise DatasetError(
                    f"no views of {shape!r} in the views table: the trials with it cannot be "
                    "expanded (render them with `icub-aff-sim imagine`)"
                )
            if not np.isfinite(cache[key][1]).all():
                raise DatasetError(f"views of {shape!r} have missing (NaN) descriptors")
        return cache[key]

    blocks_h, blocks_o, blocks_hv, blocks_ov, reps = [], [], [], [], []
    cols = {c: ok.column(c).to_pylist() for c in ("manipulator", "object", "action", "trial_id")}
    dxy = np.column_stack([ok.column("dx").to_numpy(zero_copy_only=False),
                           ok.column("dy").to_numpy(zero_copy_only=False)]).astype(np.float64)
    for i, (m, o) in enumerate(zip(cols["manipulator"], cols["object"], strict=True)):
        if not np.isfinite(dxy[i]).all():
            raise DatasetError(f"ok trial {cols['trial_id'][i]} has no effect (dx, dy is NaN)")
        kind = lookup(MANIPULATORS, "manipulator", m).kind
        hv, h = views_of(m, None)
        ov, o_ = views_of(o, kind)
        blocks_h.append(np.repeat(h, len(ov), axis=0))
        blocks_o.append(np.tile(o_, (len(hv), 1)))
        blocks_hv.append(np.repeat(hv, len(ov)))
        blocks_ov.append(np.tile(ov, len(hv)))
        reps.append(len(hv) * len(ov))
    n = int(sum(reps))
    if n == 0:
        return AFFORDANCE_SCHEMA.empty_table()
    index = np.repeat(np.arange(len(reps)), reps)
    effects = dxy[index]
    if effect_noise > 0.0:
        rng = np.random.default_rng(seed)
        effects = effects + rng.uniform(-effect_noise, effect_noise, size=effects.shape)
    h_all, o_all = np.concatenate(blocks_h), np.concatenate(blocks_o)
    columns: dict[str, pa.Array] = {}
    for j, c in enumerate(AFFORDANCE_H_COLUMNS):
        columns[c] = pa.array(h_all[:, j], pa.float64())
    for j, c in enumerate(AFFORDANCE_O_COLUMNS):
        columns[c] = pa.array(o_all[:, j], pa.float64())
    for c in ("manipulator", "object", "action", "trial_id"):
        columns[c] = pa.array(np.asarray(cols[c], dtype=object)[index], pa.string())
    columns["manipulator_view"] = pa.array(np.concatenate(blocks_hv), pa.int32())
    columns["object_view"] = pa.array(np.concatenate(blocks_ov), pa.int32())
    columns["dx"] = pa.array(effects[:, 0], pa.float64())
    columns["dy"] = pa.array(effects[:, 1], pa.float64())
    return pa.table(columns, schema=AFFORDANCE_SCHEMA)


def write_affordances(table: pa.Table, run_dir: Path, metadata: dict[str, str] | None = None) -> Path:
    """Write RUN/affordances.parquet atomically; ``metadata`` goes into the Parquet schema
    (how the table was made: noise, seed, a fingerprint of the trials and views)."""
    from .rundir import as_run

    run = as_run(run_dir)
    path = run.writable(run.affordances)
    if metadata:
        table = table.replace_schema_metadata({k: str(v) for k, v in metadata.items()})
    _atomic(path, lambda tmp: pq.write_table(table, tmp))
    return path


def read_affordances(run_dir: Path) -> tuple[pa.Table, dict[str, str]]:
    """RUN/affordances.parquet and its metadata; a foreign or corrupt file is refused."""
    from .rundir import as_run

    path = as_run(run_dir).affordances
    table = _read_table(path, AFFORDANCE_COLUMNS, "affordance", "cannot read affordance table")
    meta = {k.decode(): v.decode() for k, v in (table.schema.metadata or {}).items()
            if not k.startswith(b"ARROW:")}
    return table.select(list(AFFORDANCE_COLUMNS)).cast(AFFORDANCE_SCHEMA), meta


# --- trajectories ----------------------------------------------------------------------


def _trajectory_schema() -> pa.Schema:
    from ..models.postures import ARM_JOINTS, TORSO_JOINTS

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


def write_trajectories_part(table: pa.Table, path: Path) -> Path:
    """Write one part file of the trajectories table, atomically."""
    _atomic(Path(path), lambda tmp: pq.write_table(table, tmp))
    return Path(path)


def read_trajectories(run_dir: Path, trial_ids: Sequence[str] | None = None) -> pa.Table:
    """All trajectories of a run (RUN/trajectories/part-*.parquet), by trial id then step.

    A trial recorded twice (a campaign killed between writing its trajectory and its
    trial row is finished by running the trial again: the samples are equal) keeps the
    samples of the first part file. ``trial_ids`` keeps only those trials.
    """
    from .rundir import as_run

    parts = as_run(run_dir).trajectory_parts()
    tables, seen = [], set()
    for part in parts:
        t = _read_table(part, TRAJECTORY_COLUMNS, "trajectories",
                        damaged=_damaged_part(part, _TRAJECTORIES))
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


def recorded_trial_ids(run_dir: Path) -> set[str]:
    """Trial ids with a trajectory in RUN (only the trial_id column is read)."""
    from .rundir import as_run

    ids: set[str] = set()
    for part in as_run(run_dir).trajectory_parts():
        try:
            ids |= set(pq.read_table(part, columns=["trial_id"]).column("trial_id").to_pylist())
        except (OSError, pa.ArrowInvalid) as exc:
            raise _unreadable(part, exc, "corrupt trajectories file",
                              _damaged_part(part, _TRAJECTORIES)) from None
    return ids
