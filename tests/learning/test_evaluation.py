"""Evaluation: the paper's three experiments, tool selection, caching, missing data."""

from __future__ import annotations

import json

import numpy as np
import pytest

from icub_aff_sim.analysis.report import metrics_text, write_metrics
from icub_aff_sim.config import LearningConfig
from icub_aff_sim.core.errors import ConfigError, ModelError
from icub_aff_sim.learning.cache import model_path
from icub_aff_sim.learning.experiments import evaluate_run
from icub_aff_sim.learning.metrics import PAPER_ACCURACY, PAPER_SELECTION, criterion_met
from icub_aff_sim.learning.rows import learning_data, split
from icub_aff_sim.storage.published import import_published
from synthetic import write_synthetic_published


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    root = tmp_path_factory.mktemp("evaluation")
    import_published(write_synthetic_published(root / "src", seed=0, reps=3), root / "run")
    return root / "run"


@pytest.fixture(scope="module")
def metrics(run):
    return evaluate_run(run)


def test_accuracies_are_well_above_chance(metrics):
    acc, both = metrics.accuracy, metrics.accuracy_both_axes
    assert (metrics.chance_per_axis, metrics.chance_both_axes) == (0.2, pytest.approx(0.04))
    assert acc["hand_hand"] > 0.6  # chance 0.2; the paper: 0.72
    assert acc["tool_tool"] > 0.5
    assert acc["hand_tool"] > 0.35  # knowledge of hands transfers to tools
    assert both["hand_hand"] > 0.35  # chance 0.04
    for name in ("hand_hand", "tool_tool", "hand_tool"):
        e = metrics.experiments[name]
        assert e.accuracy == pytest.approx((e.accuracy_x + e.accuracy_y) / 2)
        assert e.accuracy_both_axes <= min(e.accuracy_x, e.accuracy_y)
    hand_rows = (15 + 15 + 13) * 12 * 2 * 4 * 3
    assert (metrics.rows.hand, metrics.rows.tool) == (hand_rows, 3 * 13 * 12 * 2 * 4 * 3)
    hh = metrics.experiments["hand_hand"]
    assert (hh.train_rows, hh.test_rows) == (int(hand_rows * 0.8), hand_rows - int(hand_rows * 0.8))
    assert metrics.experiments["hand_tool"].train_rows == hand_rows


def test_draw_selection_prefers_the_rake(metrics):
    ht, tt = metrics.selection["hand_tool"], metrics.selection["tool_tool"]
    assert ht["draw"]["rake"] > ht["draw"]["stick"] + 0.3
    assert tt["draw"]["rake"] > tt["draw"]["stick"] + 0.5
    for table in (ht, tt):  # taps and push work with every tool, as in the paper
        for action in ("tapFromRight", "tapFromLeft", "push"):
            assert min(table[action].values()) > 0.9
    generous = metrics.selection_generous["hand_tool"]["draw"]
    assert all(generous[t] >= ht["draw"][t] for t in ht["draw"])  # generous is easier
    hh = metrics.selection["hand_hand"]["draw"]
    assert hh["straight"] < min(hh["arched"], hh["bent"])
    assert set(ht) == {"tapFromRight", "tapFromLeft", "draw", "push"}
    assert set(ht["draw"]) == {"stick", "hook", "rake"}


def test_metrics_json_and_tables(run, metrics):
    path = write_metrics(run, metrics)
    data = json.loads(path.read_text())
    assert path == run / "report" / "metrics.json"
    assert set(data["accuracy"]) == {"hand_hand", "tool_tool", "hand_tool"}
    assert data["selection"]["hand_tool"]["draw"]["rake"] == metrics.selection["hand_tool"][
        "draw"]["rake"]
    assert data["paper"]["accuracy"] == PAPER_ACCURACY
    assert data == json.loads(json.dumps(metrics.to_json()))
    assert data["rows"] == {"hand": metrics.rows.hand, "tool": metrics.rows.tool}
    assert data["experiments"]["hand_hand"]["accuracy"] == metrics.accuracy["hand_hand"]
    assert data["settings"]["train_fraction"] == metrics.settings.train_fraction == 0.8
    text = metrics_text(metrics)
    assert "| 80% hand / 20% hand | " in text and "| 72.0% |" in text
    assert "| draw | rake |" in text and "| 1.00 | 0.46 |" in text  # the paper's rake on draw
    assert "Not available" not in text


def test_networks_and_table_are_cached_and_reused(run, metrics):
    files = {n: model_path(run, n) for n in ("hand_80", "tool_80", "hand_100", "tool_100")}
    assert all(p.exists() for p in files.values())
    assert (run / "affordances.parquet").exists()
    stamps = {n: p.stat().st_mtime_ns for n, p in files.items()}
    table_stamp = (run / "affordances.parquet").stat().st_mtime_ns
    again = evaluate_run(run)
    assert again.accuracy == metrics.accuracy and again.selection == metrics.selection
    assert {n: p.stat().st_mtime_ns for n, p in files.items()} == stamps  # loaded, not retrained
    assert (run / "affordances.parquet").stat().st_mtime_ns == table_stamp
    # other settings: another affordance table and other networks, the cache is not fooled
    noiseless = evaluate_run(run, hand_effect_noise=0.0)
    assert noiseless.accuracy["hand_hand"] != metrics.accuracy["hand_hand"]
    assert noiseless.settings.hand_effect_noise == 0.0
    evaluate_run(run)  # back to the defaults for the other tests


def test_hand_noise_is_applied_to_hand_rows_only(run):
    noisy = learning_data(run, LearningConfig(hand_effect_noise=0.02, seed=0))
    clean = learning_data(run, LearningConfig(hand_effect_noise=0.0, seed=0))
    delta = noisy.hand.effects - clean.hand.effects
    assert 0.019 < np.abs(delta).max() <= 0.02
    assert np.array_equal(noisy.tool.effects, clean.tool.effects)


def test_a_tampered_cached_network_is_refused(run, tmp_path):
    import shutil

    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    path = model_path(copy, "hand_100")
    data = json.loads(path.read_text())
    data["zscore"]["mean"][0] += 1.0
    path.write_text(json.dumps(data))
    with pytest.raises(ModelError, match="hand_100.json fails its checksum"):
        evaluate_run(copy)


def test_missing_tool_data_is_not_available_and_the_rest_runs(tmp_path):
    src = write_synthetic_published(tmp_path / "src", seed=1, reps=2, tools=False)
    import_published(src, tmp_path / "run")
    m = evaluate_run(tmp_path / "run")
    assert m.accuracy["hand_hand"] > 0.5
    assert m.accuracy["tool_tool"] is None and m.accuracy["hand_tool"] is None
    assert m.experiments["tool_tool"] is None
    assert m.selection["tool_tool"] is None and m.selection["hand_tool"] is None
    assert m.selection["hand_hand"]["draw"]["straight"] < 0.5
    assert m.not_available["tool_tool"] == "the run has no ok tool trials"
    assert "tool views" in m.not_available["selection_hand_tool"]
    text = metrics_text(m)
    assert "| 80% tool / 20% tool | not available |" in text and "Not available:" in text
    json.dumps(m.to_json(), allow_nan=False)  # nulls, not NaN


def test_split_is_seeded_and_disjoint():
    a_train, a_test = split(1000, 0.8, seed=3)
    b_train, b_test = split(1000, 0.8, seed=3)
    assert np.array_equal(a_train, b_train) and len(a_train) == 800 and len(a_test) == 200
    assert not set(a_train) & set(a_test) and len(set(a_train) | set(a_test)) == 1000
    assert not np.array_equal(split(1000, 0.8, seed=4)[1], a_test)
    with pytest.raises(ConfigError, match="train fraction"):
        split(10, 1.0)


def _posterior(x=None, y=None):
    px = np.asarray(x if x is not None else [0.2] * 5)
    py = np.asarray(y if y is not None else [0.2] * 5)
    return np.outer(px, py)


@pytest.mark.parametrize(
    "action, x, y, strict, generous",
    [
        # draw: EffectX bins 3-4 (toward the robot)
        ("draw", [0, 0, 0.3, 0.4, 0.3], None, True, True),
        ("draw", [0.3, 0.1, 0.15, 0.15, 0.3], None, False, True),  # 0.45 vs 0.55 / 0.4
        ("draw", [0.2] * 5, None, False, False),  # uniform: neither
        # push: EffectX bins 0-1 (away)
        ("push", [0.5, 0.2, 0.1, 0.1, 0.1], None, True, True),
        ("push", [0.2, 0.2, 0.3, 0.2, 0.1], None, False, True),
        # tapFromRight: EffectY bins 0-1 (to the robot's left); tapFromLeft: bins 3-4
        ("tapFromRight", None, [0.4, 0.3, 0.2, 0.1, 0.0], True, True),
        ("tapFromRight", None, [0.0, 0.1, 0.2, 0.3, 0.4], False, False),
        ("tapFromLeft", None, [0.0, 0.1, 0.2, 0.3, 0.4], True, True),
        ("tapFromLeft", None, [0.3, 0.05, 0.2, 0.1, 0.35], False, True),
    ],
)
def test_selection_criteria(action, x, y, strict, generous):
    p = _posterior(x, y)
    assert bool(criterion_met(p, action, "strict")[0]) is strict
    assert bool(criterion_met(p, action, "generous")[0]) is generous


def test_paper_numbers_are_those_of_the_reference():
    assert PAPER_ACCURACY == {"hand_hand": 0.72, "tool_tool": 0.58, "hand_tool": 0.53}
    assert PAPER_SELECTION["hand_tool"]["draw"] == {"stick": 0.54, "hook": 0.62, "rake": 1.0}
    assert PAPER_SELECTION["tool_tool"]["draw"] == {"stick": 0.15, "hook": 0.15, "rake": 0.46}


def test_accuracy_counts_one_point_per_correct_axis_and_ties_by_expectation():
    from icub_aff_sim.learning.metrics import accuracy
    from icub_aff_sim.learning.network import AffordanceNetwork
    from icub_aff_sim.learning.rows import AffordanceRows

    rng = np.random.default_rng(0)
    h, o = rng.normal(size=(200, 12)), rng.normal(size=(200, 12))
    a = np.where(np.arange(200) < 100, 1, 2)
    e = np.column_stack([np.full(200, 0.0), np.where(a == 1, -0.1, 0.1)])  # bins x 2, y 0 / 4
    net = AffordanceNetwork().fit(h, o, a, e)
    names = np.array(["straight"] * 3, dtype=object)
    test = AffordanceRows(h[:3], o[:3], np.array([1, 1, 1]),
                          np.array([[0.0, -0.1], [0.0, 0.1], [0.1, 0.1]]), names, names)
    acc = accuracy(net, test)
    assert (acc.x, acc.y) == (pytest.approx(2 / 3), pytest.approx(1 / 3))
    assert acc.per_axis == pytest.approx(0.5) and acc.both == pytest.approx(1 / 3)
    unseen = AffordanceRows(h[:2], o[:2], np.array([3, 3]), np.array([[0.0, 0.0], [0.1, 0.1]]),
                            names[:2], names[:2])
    acc = accuracy(net, unseen)  # draw never trained: uniform posterior, 1/5 per axis
    assert (acc.x, acc.y, acc.both, acc.unseen) == (pytest.approx(0.2), pytest.approx(0.2),
                                                    pytest.approx(0.04), 1.0)
