"""`regress` tells a simulator change from numerical noise (golden files with effects)."""

import numpy as np
import pytest

from icub_aff_sim.core.errors import DatasetError
from icub_aff_sim.learning.golden import GOLDEN_FORMAT_VERSION, compare_golden, read_golden
from icub_aff_sim.learning.golden_stats import CELL_Z, GROUP_Z

MANIPULATORS = ("straight", "bent", "arched", "stick", "rake", "hook")
OBJECTS = ("pear", "ylego")
ACTIONS = ("tapFromRight", "tapFromLeft", "draw", "push")


def _golden(shift=None, jitter=0.0, seed=0, bins_moved=()):
    """A paper-sized golden result: 48 cells of 10 trials with 2 cm sds, one prediction
    per cell; ``shift(m, o, a)`` adds to the means [m], ``jitter`` is sampling noise of
    the means in units of their standard error."""
    rng = np.random.default_rng(seed)
    effects, predictions = {}, {}
    se = 0.02 / np.sqrt(10)
    for m in MANIPULATORS:
        for o in OBJECTS:
            for a in ACTIONS:
                mean = np.array([0.05, -0.02]) + jitter * se * rng.normal(size=2)
                if shift is not None:
                    mean = mean + shift(m, o, a)
                effects[f"{m}/{o}/{a}"] = {"n": 10, "mean": mean.tolist(), "sd": [0.02, 0.02]}
                key = f"hand_100/{m}/{o}/{a}"
                bins = [3, 1] if key not in bins_moved else [4, 1]
                post = np.full((5, 5), 0.04)
                predictions[key] = {"bins": bins, "posterior": post.tolist()}
    return {"format_version": GOLDEN_FORMAT_VERSION, "settings": {"seed": 0},
            "effects": effects, "predictions": predictions}


def test_identical_trials_make_every_moved_prediction_a_change():
    golden = _golden()
    report = compare_golden(_golden(bins_moved=("hand_100/bent/pear/draw",)), golden)
    assert report.trials_identical is True
    assert len(report.changes) == 1 and "hand_100/bent/pear/draw" in report.changes[0]


def test_noise_in_the_trials_moves_predictions_without_a_change():
    golden = _golden()
    # the means resampled (0.7 of their standard error: trials partly the same), two bins moved
    current = _golden(jitter=0.7, seed=1, bins_moved=("hand_100/hook/pear/push",
                                                      "hand_100/stick/ylego/draw"))
    report = compare_golden(current, golden)
    assert report.changes == ()
    assert report.trials_identical is False
    assert "numerical noise" in report.noise[0]
    assert any("hand_100/hook/pear/push" in line for line in report.noise)


def test_a_centimetre_more_draw_is_a_change_though_no_cell_alone_shows_it():
    golden = _golden()
    current = _golden(jitter=0.7, seed=2,
                      shift=lambda m, o, a: np.array([0.01, 0.0]) if a == "draw" else 0.0)
    report = compare_golden(current, golden)
    # 1 cm is 1.1 standard errors of a cell's difference: no cell beyond CELL_Z ...
    assert not any(line.startswith("effects ") and "/draw" in line and "z " in line
                   for line in report.changes)
    # ... but the 12 draw cells pooled are
    assert any(line.startswith("effects of action draw dx") for line in report.changes)
    assert CELL_Z > 1.1 and GROUP_Z < 1.1 * np.sqrt(12)


def test_a_heavier_pear_that_slows_its_pushes_is_a_change():
    golden = _golden()
    current = _golden(jitter=0.7, seed=3, shift=lambda m, o, a: np.array(
        [-0.015, 0.0]) if o == "pear" else 0.0)
    report = compare_golden(current, golden)
    assert any(line.startswith("effects of object pear dx") for line in report.changes)
    assert not any("object ylego" in line for line in report.changes)


def test_strict_tolerance_compares_predictions_whatever_the_trials():
    golden = _golden()
    current = _golden(jitter=0.7, seed=1, bins_moved=("hand_100/hook/pear/push",))
    assert compare_golden(current, golden).changes == ()
    strict = compare_golden(current, golden, tolerance=1e-6)
    assert any("hand_100/hook/pear/push" in c for c in strict.changes)


def test_a_version_one_golden_file_is_compared_by_its_predictions():
    golden = _golden(bins_moved=("hand_100/rake/pear/draw",))
    del golden["effects"]
    golden["format_version"] = 1
    report = compare_golden(_golden(jitter=0.7, seed=1), golden)
    assert report.trials_identical is None
    assert any("hand_100/rake/pear/draw" in c for c in report.changes)


def _paired(shift=None, noise_share=0.33, stable_moved=0.0, seed=0):
    """Golden and current results with paired trials: 480 trials, 10 per cell, each with
    the golden noise probe; in the current one, ``noise_share`` of the trials that
    amplify noise move by up to 3 cm either way, ``stable_moved`` of the stable ones
    move a little, and ``shift(m, o, a)`` is added to every trial of a cell [m]."""
    rng = np.random.default_rng(seed)
    golden, current = _golden(), _golden()
    gt, ct = {}, {}
    for m in MANIPULATORS:
        for o in OBJECTS:
            for a in ACTIONS:
                for r in range(10):
                    t = f"{m}-{o}-{a}-{r:03d}"
                    x, y = -0.4 + 0.01 * r, -0.2
                    eff = np.array([0.05, -0.02]) + 0.02 * rng.normal(size=2)
                    probe = 10 ** rng.uniform(-12, -1)  # amplification of the 1e-9 nudge
                    gt[t] = [x, y, *eff.tolist(), probe]
                    now = eff.copy()
                    if probe >= 1e-9 and rng.random() < noise_share / 0.73:
                        now = now + rng.uniform(-0.03, 0.03, 2)
                    if probe < 1e-9 and rng.random() < stable_moved:
                        now = now + rng.uniform(-0.003, 0.003, 2)
                    if shift is not None:
                        now = now + shift(m, o, a)
                    ct[t] = [x, y, *now.tolist()]
    golden["trials"], current["trials"] = gt, ct
    current["effects"] = {k: dict(v, mean=[v["mean"][0] + 1e-6, v["mean"][1]])
                          for k, v in current["effects"].items()}  # not identical
    return current, golden


def test_paired_trials_scattered_by_noise_are_no_change():
    for seed in range(3):
        current, golden = _paired(seed=seed, stable_moved=0.02)
        report = compare_golden(current, golden)
        assert report.changes == (), report.changes
        assert "numerical noise" in report.noise[0]


def test_paired_draws_a_centimetre_longer_are_a_change():
    # a change made on one machine: no other trial moved (on the paper run 30 draws moved,
    # by +0.89 cm at the median)
    current, golden = _paired(seed=1, noise_share=0.0, shift=lambda m, o, a: np.array(
        [0.009, 0.0]) if a == "draw" and m in ("rake", "hook") else 0.0)
    report = compare_golden(current, golden)
    assert any(c.startswith("effects of action draw") and "further" in c for c in report.changes)
    assert not any("action push" in c for c in report.changes)


def test_paired_stable_trials_moved_by_a_heavier_object_are_a_change():
    current, golden = _paired(seed=2, stable_moved=0.0)
    for t, v in current["trials"].items():  # the pear's every trial moves a little, any way
        if "-pear-" in t:
            v[2] += 0.0005 * (1 if hash(t) % 2 else -1)
    report = compare_golden(current, golden)
    assert any(c.startswith("effects of object pear") and "do not amplify" in c
               for c in report.changes)
    assert not any("object ylego" in c for c in report.changes)


@pytest.mark.parametrize("text, says", [
    ('{"predictions": {}, "effects": []}', "'effects' is not an object"),
    ('{"predictions": {}, "effects": {"a/b/c": {"n": 1, "mean": [0]}}}', "effects 'a/b/c'"),
    ('{"predictions": {}, "trials": {"t": 5}}', "trial 't'"),
    ('{"predictions": {}, "trials": {"t": [1, 2, 3, "x"]}}', "trial 't'"),
    ('{"predictions": [], "trials": {}}', "'predictions' is not an object"),
    ('{"predictions": {}, "settings": null}', "'settings' is not an object"),
    ('{"predictions": {"q": {"bins": [1, 2]}}}', "prediction 'q'"),
    ('{"predictions": {"q": {"bins": [1], "posterior": []}}}', "prediction 'q'"),
    ('{"predictions": {"q": null}}', "prediction 'q'"),
])
def test_a_damaged_golden_file_is_refused_with_what_to_do(tmp_path, text, says):
    path = tmp_path / "golden.json"
    path.write_text(text)
    with pytest.raises(DatasetError, match="rewrite it with --update") as err:
        read_golden(path)
    assert says in str(err.value)
