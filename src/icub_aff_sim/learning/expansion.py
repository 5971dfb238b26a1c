"""The affordance rows: every ok trial expanded by the views of its manipulator and its
object (the view augmentation of docs/reference.md section 5).
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa

from ..core.errors import DatasetError
from ..core.names import MANIPULATORS, NETWORK_DESCRIPTORS, lookup
from ..storage.schema import (
    AFFORDANCE_H_COLUMNS,
    AFFORDANCE_O_COLUMNS,
    AFFORDANCE_SCHEMA,
    VIEW_SET_COLUMN,
    ok_trials,
)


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


__all__ = ["expand_affordances", "shape_views"]
