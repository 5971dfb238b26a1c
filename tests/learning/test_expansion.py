"""The affordance rows: every ok trial paired with every view of its manipulator and of its
object (the views of its own published file), with seeded effect noise.

The synthetic dataset they read is tests/synthetic.py's.
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest

from icub_aff_sim.core.errors import DatasetError
from icub_aff_sim.learning.expansion import expand_affordances
from icub_aff_sim.storage.schema import AFFORDANCE_COLUMNS, read_views
from icub_aff_sim.storage.tables import read_trials


def test_expansion_pairs_every_view_and_adds_seeded_noise(imported):
    _, run, _ = imported
    trials, views = read_trials(run), read_views(run / "views" / "views.parquet")
    hand = trials.filter(pa.compute.starts_with(trials.column("trial_id"), "pub-hand"))
    table = expand_affordances(hand, views)
    assert table.column_names == list(AFFORDANCE_COLUMNS)
    per_trial = {"straight": 15, "arched": 15, "bent": 13}
    expected = sum(per_trial[m] * 12 for m in hand.column("manipulator").to_pylist())
    assert table.num_rows == expected  # 12 hand-file views of each object
    first = table.slice(0, 12 * 15).to_pylist()
    assert {r["trial_id"] for r in first} == {"pub-hand-0001"}
    assert [r["object_view"] for r in first[:13]] == [*range(12), 0]
    assert [r["manipulator_view"] for r in first[11:13]] == [0, 1]
    assert {r["dx"] for r in first} == {hand.column("dx")[0].as_py()}  # no noise: the trial's

    noisy = expand_affordances(hand, views, effect_noise=0.02, seed=7)
    delta = (np.asarray(noisy.column("dx")) - np.asarray(table.column("dx")))
    assert np.abs(delta).max() <= 0.02 and np.abs(delta).max() > 0.019
    assert abs(delta.mean()) < 0.001  # uniform, centred
    again = expand_affordances(hand, views, effect_noise=0.02, seed=7)
    assert again.column("dy").to_pylist() == noisy.column("dy").to_pylist()
    other = expand_affordances(hand, views, effect_noise=0.02, seed=8)
    assert other.column("dy").to_pylist() != noisy.column("dy").to_pylist()

    tool = trials.filter(pa.compute.starts_with(trials.column("trial_id"), "pub-tool"))
    tool_rows = expand_affordances(tool, views)
    # a tool trial pairs with the tool file's views of the object (view ids 12..23)
    assert set(tool_rows.column("object_view").to_pylist()) == set(range(12, 24))
    assert tool_rows.num_rows == tool.num_rows * 13 * 12


def test_expansion_refuses_shapes_without_views(imported):
    _, run, _ = imported
    views = read_views(run / "views" / "views.parquet")
    no_rake = views.filter(pa.compute.not_equal(views.column("shape"), "rake"))
    with pytest.raises(DatasetError, match="no views of 'rake'"):
        expand_affordances(read_trials(run), no_rake)
    with pytest.raises(DatasetError, match="effect noise must be"):
        expand_affordances(read_trials(run), views, effect_noise=-1)
