"""The affordance rows of a run: expanded from its ok trials and views, cached, split.

RUN/affordances.parquet holds the expanded H O A E table (hand rows with the paper's
effect noise, docs/reference.md section 5) and is reused while the trials, views, noise
and seed it was made from are unchanged. Also the views a query asks for: a run's
manipulators and objects, and the views of one manipulator and object.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa

from ..config import LearningConfig
from ..core.errors import ConfigError, DatasetError
from ..core.names import MANIPULATORS, OBJECTS, POSTURES, TOOLS, Action, object_kind
from ..models.catalog import ToolCatalog
from ..storage.rundir import RunDir, as_run
from ..storage.schema import AFFORDANCE_H_COLUMNS, AFFORDANCE_O_COLUMNS, ok_trials, read_views
from ..storage.tables import read_affordances, write_affordances
from .expansion import expand_affordances, shape_views

MIN_ROWS = 10  # fewer expanded rows than this: an experiment is not available


@dataclass(frozen=True)
class AffordanceRows:
    """Expanded rows as arrays: features (n, 12) each, action ids (n,), effects (n, 2) [m]."""

    manipulator_features: np.ndarray
    object_features: np.ndarray
    actions: np.ndarray
    effects: np.ndarray
    manipulator: np.ndarray
    object: np.ndarray

    @classmethod
    def from_table(cls, table: pa.Table) -> AffordanceRows:
        def matrix(cols):
            return np.column_stack([table.column(c).to_numpy(zero_copy_only=False)
                                    for c in cols]).astype(np.float64)

        labels = {a.label: a.value for a in Action}
        actions = np.asarray([labels[a] for a in table.column("action").to_pylist()], np.int64)
        return cls(
            matrix(AFFORDANCE_H_COLUMNS), matrix(AFFORDANCE_O_COLUMNS), actions,
            matrix(("dx", "dy")),
            np.asarray(table.column("manipulator").to_pylist(), dtype=object),
            np.asarray(table.column("object").to_pylist(), dtype=object),
        )

    def __len__(self) -> int:
        return len(self.actions)

    def subset(self, index: np.ndarray) -> AffordanceRows:
        return AffordanceRows(self.manipulator_features[index], self.object_features[index],
                              self.actions[index], self.effects[index],
                              self.manipulator[index], self.object[index])

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return self.manipulator_features, self.object_features, self.actions, self.effects


def split(n: int, train_fraction: float = 0.8, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A seeded random split of n rows: (train indices, test indices)."""
    if not 0.0 < train_fraction < 1.0:
        raise ConfigError(f"train fraction must be within (0, 1), got {train_fraction}")
    perm = np.random.default_rng(seed).permutation(n)
    k = int(math.floor(n * train_fraction))
    return np.sort(perm[:k]), np.sort(perm[k:])


@dataclass
class LearningData:
    """What the learning stage reads from a run: expanded rows per kind and the views."""

    run_dir: Path
    hand: AffordanceRows | None
    tool: AffordanceRows | None
    views: pa.Table
    trial_manipulators: tuple[str, ...]
    trial_objects: tuple[str, ...]
    hand_effect_noise: float
    seed: int
    trials: pa.Table | None = None  # every trial row of the run (ok or not)
    tool_effect_noise: float = 0.0
    catalog: ToolCatalog = ToolCatalog.builtin()  # the run's manipulators

    def usable(self, kind: str) -> AffordanceRows | None:
        """The rows of ``kind`` ("hand", "tool") when there are enough to learn from."""
        rows = getattr(self, kind)
        return rows if rows is not None and len(rows) >= MIN_ROWS else None


@dataclass(frozen=True)
class RowCounts:
    """How many expanded rows a run has of each kind."""

    hand: int
    tool: int

    @classmethod
    def of(cls, data: LearningData) -> RowCounts:
        return cls(*(0 if getattr(data, k) is None else len(getattr(data, k))
                     for k in ("hand", "tool")))

    def to_json(self) -> dict:
        return {"hand": self.hand, "tool": self.tool}


def _digest_columns(h, table: pa.Table, columns) -> None:
    for c in columns:
        col = table.column(c)
        h.update(c.encode())
        if pa.types.is_string(col.type):
            h.update("\x1f".join(map(str, col.to_pylist())).encode())
        else:
            h.update(np.ascontiguousarray(col.to_numpy(zero_copy_only=False)).tobytes())


def _inputs_digest(trials: pa.Table, views: pa.Table) -> str:
    h = hashlib.sha256()
    _digest_columns(h, trials, ("trial_id", "manipulator", "object", "action", "status",
                                "dx", "dy"))
    _digest_columns(h, views, views.column_names)
    return h.hexdigest()


def load_views(run_dir: Path | RunDir) -> pa.Table:
    run = as_run(run_dir)
    path = run.views_table
    if not path.exists():
        raise DatasetError(f"{run.root} has no views table ({path}): render the shapes with "
                           f"`icub-aff-sim imagine ... --out {run.views_dir}`")
    return read_views(path)


def learning_data(run_dir: Path | RunDir, config: LearningConfig | None = None,
                  write_cache: bool = True) -> LearningData:
    """The run's affordance rows, split by kind, with the effect noise and seed of
    ``config`` (default: the paper's values). Reuses RUN/affordances.parquet when it was
    made from the same trials, views, noise and seed; otherwise expands the ok trials
    (hand rows with uniform effect noise of half-width ``hand_effect_noise`` [m], tool
    rows with ``tool_effect_noise``, none in the paper) and writes it (unless
    ``write_cache`` is off: a run only read, such as the test run of a transfer, is left
    as it is)."""
    config = LearningConfig() if config is None else config
    hand_effect_noise, seed = config.hand_effect_noise, config.seed
    tool_effect_noise = config.tool_effect_noise
    run = as_run(run_dir).require_run()
    run_dir = run.root
    trials = run.trials()
    views = load_views(run)
    ok = ok_trials(trials)
    if ok.num_rows == 0:
        raise DatasetError(f"{run_dir} has no ok trials (RUN/trials/part-*.parquet)")
    meta_wanted = {
        "format_version": "1",
        "hand_effect_noise": repr(float(hand_effect_noise)),
        "tool_effect_noise": repr(float(tool_effect_noise)),
        "seed": str(int(seed)),
        "inputs": _inputs_digest(trials, views),
    }
    table = None
    if run.affordances.exists():
        try:
            cached, meta = read_affordances(run)
            if all(meta.get(k) == v for k, v in meta_wanted.items()):
                table = cached
        except DatasetError:
            table = None  # unreadable cache: rebuilt below
    catalog = ToolCatalog.of_run(run)
    # a tool family's trials are graded (tool_benchmark), not learned from
    family = set(catalog.family_names)
    fam = np.asarray([m in family for m in ok.column("manipulator").to_pylist()], bool)
    if fam.any():
        ok = ok.filter(pa.array(~fam))
        if ok.num_rows == 0:
            raise DatasetError(f"{run_dir} has no ok trials outside its tool family")
    if table is None:
        kinds = np.asarray([MANIPULATORS[m].kind if m in MANIPULATORS else "?"
                            for m in ok.column("manipulator").to_pylist()], dtype=object)
        unknown = sorted(set(np.asarray(ok.column("manipulator").to_pylist(), dtype=object)
                             [kinds == "?"]))
        if unknown:
            raise DatasetError(f"trials name unknown manipulators {unknown}; known: "
                               f"{', '.join(MANIPULATORS)}")
        hand = expand_affordances(ok.filter(pa.array(kinds == "hand")), views,
                                  effect_noise=hand_effect_noise, seed=seed)
        tool = expand_affordances(ok.filter(pa.array(kinds == "tool")), views,
                                  tool_effect_noise, seed)
        table = pa.concat_tables([hand, tool])
        if write_cache:
            write_affordances(table, run, meta_wanted)
    kinds = np.asarray([MANIPULATORS[m].kind for m in table.column("manipulator").to_pylist()],
                       dtype=object)
    rows = AffordanceRows.from_table(table)
    hand_idx, tool_idx = np.flatnonzero(kinds == "hand"), np.flatnonzero(kinds == "tool")
    return LearningData(
        run_dir,
        rows.subset(hand_idx) if len(hand_idx) else None,
        rows.subset(tool_idx) if len(tool_idx) else None,
        views,
        tuple(dict.fromkeys(ok.column("manipulator").to_pylist())),
        tuple(dict.fromkeys(ok.column("object").to_pylist())),
        float(hand_effect_noise),
        int(seed),
        trials,
        float(tool_effect_noise),
        catalog,
    )


def manipulator_views(views: pa.Table, kind: str,
                      catalog: ToolCatalog | None = None) -> dict[str, np.ndarray]:
    """{name: (n, 12) views} of the hand postures, built-in tools or (``"family"``) the
    generated tools of ``catalog`` present in the views table."""
    names = (POSTURES if kind == "hand" else TOOLS if kind == "tool"
             else (catalog or ToolCatalog.builtin()).family_names)
    present = set(views.column("shape").to_pylist())
    return {m: shape_views(views, m)[1] for m in names if m in present}


def object_views(views: pa.Table, kind: str, only: str | None = None) -> dict[str, np.ndarray]:
    """{object: (n, 12) views} usable with a manipulator of ``kind`` (its view set)."""
    present = set(views.column("shape").to_pylist())
    names = [only] if only is not None else [o for o in OBJECTS if o in present]
    out = {}
    for o in names:
        v = shape_views(views, o, kind)[1]
        if len(v):
            out[o] = v
    return out


def choose_training(data: LearningData, train: str) -> str:
    """Which rows a query network is trained on: ``hand``, ``tool`` or ``auto`` (hands if
    the run has hand trials, else tools)."""
    if train == "auto":
        train = "hand" if data.hand is not None else "tool"
    if train not in ("hand", "tool"):
        raise ConfigError(f"unknown training set {train!r}; known: auto, hand, tool")
    if getattr(data, train) is None:
        raise DatasetError(f"the run has no ok {train} trials to train on")
    return train


def query_views(data: LearningData, manipulator: str, obj: str) -> tuple[np.ndarray, np.ndarray]:
    """The views of a manipulator and of an object (from the object's view set for that
    kind of manipulator), refusing unknown names or shapes without views."""
    kind = data.catalog.manipulator(manipulator).kind
    object_kind(obj)
    m = shape_views(data.views, manipulator)[1]
    o = shape_views(data.views, obj, kind)[1]
    for name, v in ((manipulator, m), (obj, o)):
        if len(v) == 0:
            raise DatasetError(f"the run's views table has no views of {name}")
    return m, o


__all__ = [
    "MIN_ROWS",
    "AffordanceRows",
    "LearningData",
    "RowCounts",
    "choose_training",
    "learning_data",
    "load_views",
    "manipulator_views",
    "object_views",
    "query_views",
    "split",
]
