"""Transfer between runs, the action-only baseline and measured success.

A synthetic pair of runs built from tables (no physics) has a known answer: run A holds
straight and arched hand trials, run B the same hand trials and stick and rake trials
whose views are exactly the straight and arched hand's and whose effects follow the
same rule (only the arched hand and the rake draw). A's hand-trained network must then
predict B's tools perfectly, while knowing the action alone cannot tell the stick's
draw from the rake's.

The tests on the real iCub's data need the published dataset (../shared/datasets/
hand-posture-affordances relative to the repository, or ICUB_AFF_SIM_REAL_DATA) and
are skipped with that reason without it.
"""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path

import numpy as np
import pytest

from icub_aff_sim.cli import main
from icub_aff_sim.core.names import DESCRIPTORS, NETWORK_DESCRIPTORS
from icub_aff_sim.learning.cache import model_path, trained_network
from icub_aff_sim.learning.expansion import shape_views
from icub_aff_sim.learning.experiments import evaluate_run
from icub_aff_sim.learning.metrics import (
    action_only_accuracy,
    measured_success,
    measured_success_counts,
    view_selection,
)
from icub_aff_sim.learning.rows import AffordanceRows, learning_data, load_views, object_views
from icub_aff_sim.learning.transfer import transfer_path, transfer_runs
from icub_aff_sim.storage.schema import trials_table, views_table, write_part
from icub_aff_sim.storage.tables import write_views

ROOT = Path(__file__).parents[2]
ACTIONS = ("tapFromRight", "tapFromLeft", "draw", "push")
# (dx, dy) [m] per action; draw moves the object only with a "curved" manipulator.
# Every value sits far from the bin edges (+-0.025, +-0.06), so the hand rows' effect
# noise (+-0.02) moves none of them to another bin.
EFFECT = {"tapFromRight": (0.0, -0.1), "tapFromLeft": (0.0, 0.1), "push": (-0.1, 0.0)}
CURVED = {"arched", "rake"}
# repetitions per (manipulator, action): the arched hand draws 3 times, the straight
# hand twice, so the action-only guess for draw is "toward the robot"; the straight
# hand pushes 3 times so that both hands have the same number of rows
REPS = {("straight", "push"): 3, ("arched", "draw"): 3}


def _draw(m: str) -> tuple[float, float]:
    return (0.1, 0.0) if m in CURVED else (0.0, 0.0)


def _views(shapes: dict[str, str], n_views: dict[str, int]) -> list[dict]:
    """Views of each shape from the prototype it is named after (stick -> straight)."""
    rng = np.random.default_rng(5)
    base = {"straight": np.linspace(0.2, 0.9, 13), "arched": np.linspace(0.9, 0.2, 13),
            "pear": np.full(13, 0.5)}
    jitter = {p: rng.normal(0, 0.01, size=(n_views[p], 13)) for p in base}
    rows = []
    for shape, proto in shapes.items():
        for v in range(n_views[proto]):
            d = base[proto] + jitter[proto][v]
            rows.append({"shape": shape, "view": v, **dict(zip(DESCRIPTORS, d, strict=True))})
    return rows


def _trials(manipulators: tuple[str, ...]) -> list[dict]:
    rows = []
    for m in manipulators:
        for a in ACTIONS:
            for r in range(REPS.get((m, a), 2)):
                dx, dy = _draw(m) if a == "draw" else EFFECT[a]
                rows.append({
                    "trial_id": f"{m}-pear-{a}-{r}", "manipulator": m, "object": "pear",
                    "action": a, "repetition": r, "seed": 0, "status": "ok", "reason": "",
                    "init_x": -0.4, "init_y": -0.2, "final_x": -0.4 + dx, "final_y": -0.2 + dy,
                    "dx": dx, "dy": dy, "touched": True, "object_yaw": 0.0, "friction": 1.0,
                    "mass": 1.0, "sim_time": 1.0})
    # a trial that did not run counts for nothing
    rows.append({**rows[0], "trial_id": f"{manipulators[0]}-pear-unsafe", "status": "unsafe",
                 "reason": "test", "dx": math.nan, "dy": math.nan})
    return rows


def _run(path: Path, manipulators: tuple[str, ...]) -> Path:
    protos = {"straight": "straight", "arched": "arched", "stick": "straight",
              "rake": "arched", "pear": "pear"}
    shapes = {m: protos[m] for m in (*manipulators, "pear")}
    write_views(views_table(_views(shapes, {"straight": 4, "arched": 4, "pear": 3})),
                path / "views")
    write_part(trials_table(_trials(manipulators)), path / "trials" / "part-0.parquet")
    return path


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    root = tmp_path_factory.mktemp("transfer")
    return (_run(root / "sim", ("straight", "arched")),
            _run(root / "robot", ("straight", "arched", "stick", "rake")))


@pytest.fixture(scope="module")
def result(pair):
    return transfer_runs(*pair)


def test_transfer_known_answer(result):
    acc, base = result.accuracy, result.baseline_action_only
    # the shapes tell the stick from the rake: every axis of every row right
    assert acc["hand_hand"] == pytest.approx(1.0) and acc["hand_tool"] == pytest.approx(1.0)
    assert result.pairs["hand_tool"].accuracy_both_axes == pytest.approx(1.0)
    assert base["hand_tool"] == result.pairs["hand_tool"].baseline_action_only
    # the action alone: draw predicted "toward the robot" (3 arched draws vs 2 straight);
    # right on the rake's half of the tool draw rows, x wrong on 48 of 192 tool rows
    assert base["hand_tool"] == pytest.approx((1 - 24 / 192 + 1) / 2)
    # hand rows: the straight hand's 2 of 5 draws wrong, 24 of 216 rows
    assert base["hand_hand"] == pytest.approx((1 - 24 / 216 + 1) / 2)
    assert result.pairs["hand_tool"].gain_over_baseline == pytest.approx(0.0625)
    # the test run's own networks are trained and tested on its rows
    assert result.reference["hand_tool"] == pytest.approx(1.0)
    assert result.reference["tool_tool"] == pytest.approx(1.0)
    # A has no tool trials: nothing trained on tools
    assert acc["tool_hand"] is None and acc["tool_tool"] is None
    assert "has no ok tool trials" in result.not_available["tool_tool"]
    assert (result.test_rows.hand, result.test_rows.tool) == (18 * 12, 16 * 12)
    assert result.to_json()["rows"]["test"] == {"hand": 18 * 12, "tool": 16 * 12}


def test_transfer_selection_and_measured_success(result):
    sel = result.selection["hand_tool"]
    assert sel["draw"] == {"stick": 0.0, "rake": 1.0}
    for a in ("tapFromRight", "tapFromLeft", "push"):
        assert sel[a] == {"stick": 1.0, "rake": 1.0}
    assert result.selection["tool_tool"] is None
    assert result.measured_success["draw"] == {"stick": 0.0, "rake": 1.0}
    assert result.success_counts["draw"] == {"stick": (0, 2), "rake": (2, 2)}
    assert result.to_json()["measured_success_counts"]["draw"] == {"stick": [0, 2], "rake": [2, 2]}
    assert result.measured_success["push"] == {"stick": 1.0, "rake": 1.0}
    # the diagnosis: to the hand-trained network the stick is the straight hand, the rake
    # the arched one; the hands' effects are the same in both runs
    looks = result.looks_like
    assert looks["stick"]["straight"] == pytest.approx(1.0) and looks["stick"]["arched"] == 0.0
    assert looks["rake"]["arched"] == pytest.approx(1.0) and looks["rake"]["straight"] == 0.0
    cells = result.effect_cells
    assert set(cells) == {"straight", "arched"}
    assert cells["arched"]["draw"].overlap_x == pytest.approx(1.0)
    assert cells["arched"]["draw"].test_x == [0, 0, 0, 0, 1.0]
    bins = result.pairs["hand_tool"].bins["draw"]
    assert bins.observed_x == pytest.approx([0, 0, 0.5, 0, 0.5])
    assert bins.predicted_x == pytest.approx(bins.observed_x)


def test_transfer_cli_json_schema_and_cached_networks(pair, capsys):
    a, b = pair
    assert main(["transfer", "--train", str(a), "--test", str(b), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    path = transfer_path(a, b)
    assert path == a / "report" / "transfer-robot.json"
    assert json.loads(path.read_text()) == printed
    keys = {"hand_hand", "hand_tool", "tool_hand", "tool_tool"}
    for k in ("accuracy", "baseline_action_only", "reference"):
        assert set(printed[k]) == keys
    assert printed["train"] == str(a) and printed["test"] == str(b)
    assert set(printed["selection"]["hand_tool"]["draw"]) == {"stick", "rake"}
    assert set(printed["measured_success"]) == set(ACTIONS)
    # networks cached in A/models; B is left as it was
    stamps = {n: model_path(a, n).stat().st_mtime_ns for n in ("hand_100", "transfer-robot-hand_100")}
    assert not (b / "models").exists() and not (b / "affordances.parquet").exists()
    assert main(["transfer", "--train", str(a), "--test", str(b)]) == 0
    out = capsys.readouterr().out
    assert "| hand -> tool | 100.0% | 93.8% | +6.2 | 100.0% |" in out
    assert "| draw | rake | 1.00 | 1.00 | 1.00 (2/2) |" in out
    assert {n: model_path(a, n).stat().st_mtime_ns for n in stamps} == stamps


def test_transfer_refusals_are_one_line(pair, tmp_path, capsys):
    a, _ = pair
    published = tmp_path / "published"
    published.mkdir()
    (published / "cont_eff_noheader.txt").write_text("")
    for test, message in ((tmp_path / "missing", "does not exist"),
                          (published, "is a published-format folder, not a run: import it")):
        assert main(["transfer", "--train", str(a), "--test", str(test)]) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and message in err, err


def test_action_only_accuracy_counts_the_majority_bin():
    def rows(actions, effects):
        n = len(actions)
        z = np.zeros((n, 12))
        return AffordanceRows(z, z, np.asarray(actions), np.asarray(effects, float),
                              np.asarray(["straight"] * n, object), np.asarray(["pear"] * n, object))

    train = rows([3, 3, 3, 4], [(0.1, 0.0), (0.1, 0.0), (0.0, 0.0), (-0.1, 0.0)])
    test = rows([3, 3, 4, 1], [(0.1, 0.0), (0.0, 0.0), (-0.1, -0.1), (0.0, -0.1)])
    acc = action_only_accuracy(train, test)
    # draw -> x bin 4 (2 of 3), push -> x bin 0; y bin 2; tapFromRight never trained: 1/5
    assert acc.x == pytest.approx((1 + 0 + 1 + 0.2) / 4)
    assert acc.y == pytest.approx((1 + 1 + 0 + 0.2) / 4)
    assert acc.unseen == pytest.approx(0.25)
    # a tie between two bins scores half
    tie = action_only_accuracy(rows([3, 3], [(0.1, 0.0), (0.0, 0.0)]), rows([3], [(0.1, 0.0)]))
    assert tie.x == pytest.approx(0.5)


def test_measured_success_thresholds():
    rows = [{"trial_id": str(i), "manipulator": m, "object": "pear", "action": a,
             "repetition": 0, "seed": 0, "status": s, "reason": "", "init_x": 0.0,
             "init_y": 0.0, "final_x": dx, "final_y": dy, "dx": dx, "dy": dy, "touched": True,
             "object_yaw": 0.0, "friction": 1.0, "mass": 1.0, "sim_time": 1.0}
            for i, (m, a, dx, dy, s) in enumerate([
                ("rake", "draw", 0.025, 0.0, "ok"), ("rake", "draw", 0.0249, 0.0, "ok"),
                ("rake", "draw", 0.2, 0.0, "unstable"),
                ("stick", "push", -0.03, 0.0, "ok"), ("stick", "push", -0.02, 0.0, "ok"),
                ("stick", "tapFromRight", 0.0, -0.03, "ok"),
                ("stick", "tapFromLeft", 0.0, 0.02, "ok")])]
    table = trials_table(rows)
    assert measured_success_counts(table)["draw"] == {"rake": (1, 2)}  # the unstable one: not counted
    assert measured_success(table) == {"tapFromRight": {"stick": 1.0}, "tapFromLeft": {"stick": 0.0},
                                       "draw": {"rake": 0.5}, "push": {"stick": 0.5}}


def test_evaluate_reports_baselines_and_measured_success(pair, tmp_path, capsys):
    import shutil

    a, b = (shutil.copytree(p, tmp_path / p.name) for p in pair)
    for f in (a / "models").glob("transfer-*"):
        f.unlink()
    m = evaluate_run(b)
    assert set(m.baseline_action_only) == {"hand_hand", "tool_tool", "hand_tool"}
    assert m.baseline_action_only["hand_tool"] == pytest.approx((1 - 24 / 192 + 1) / 2)
    assert m.accuracy["hand_tool"] == pytest.approx(1.0)
    assert m.measured_success["draw"] == {"straight": 0.0, "arched": 1.0, "stick": 0.0,
                                             "rake": 1.0}
    assert main(["evaluate", str(b)]) == 0
    out = capsys.readouterr().out
    assert "| 100% hand / 100% tool | 100.0% | 100.0% | 53.0% | 93.8% | +6.2 |" in out
    assert "| draw | 0.00 | 1.00 | 0.00 | 1.00 |" in out
    # B's networks, saved by its evaluate for the very rows a transfer tests on, are read
    # from B rather than trained again into A
    r = transfer_runs(a, b)
    assert r.references["hand_tool"].model == str(model_path(b, "hand_100"))
    assert not list((a / "models").glob("transfer-*"))
    assert r.reference["hand_tool"] == pytest.approx(1.0)


# --- the real iCub's data -------------------------------------------------------------

def _real_data() -> Path | None:
    env = os.environ.get("ICUB_AFF_SIM_REAL_DATA")
    path = Path(env) if env else ROOT.parent / "shared" / "datasets" / "hand-posture-affordances"
    return path if (path / "cont_eff_noheader.txt").exists() else None


REAL = _real_data()
needs_real = pytest.mark.skipif(
    REAL is None, reason="the published real-iCub dataset is absent (get the folder "
    "hand-posture-affordances of github.com/vislab-tecnico-lisboa/affordance-datasets into "
    "../shared/datasets/ or set ICUB_AFF_SIM_REAL_DATA)")


@pytest.fixture(scope="module")
def real_run(tmp_path_factory):
    from icub_aff_sim.storage.published import import_published

    out = tmp_path_factory.mktemp("real") / "real"
    import_published(REAL, out)
    return out


@needs_real
def test_real_robot_evaluate_matches_the_published_figures(real_run):
    m = evaluate_run(real_run)
    acc, base = m.accuracy, m.baseline_action_only
    # measured with this pipeline (the paper: 72 / 58 / 53)
    assert acc["hand_hand"] == pytest.approx(0.701, abs=0.005)
    assert acc["tool_tool"] == pytest.approx(0.563, abs=0.005)
    assert acc["hand_tool"] == pytest.approx(0.520, abs=0.005)
    # the shapes add 1.3-2.8 points to knowing the action on the real data
    assert base["hand_hand"] == pytest.approx(0.683, abs=0.005)
    assert base["tool_tool"] == pytest.approx(0.541, abs=0.005)
    assert base["hand_tool"] == pytest.approx(0.507, abs=0.005)
    draw = m.selection["hand_tool"]["draw"]
    assert draw == {"stick": pytest.approx(0.54, abs=0.005), "hook": 1.0, "rake": 1.0}
    # the robot's own draws: rake 19 of 20, hook 14 of 20, stick none
    measured = m.measured_success["draw"]
    assert (measured["stick"], measured["hook"], measured["rake"]) == (0.0, 0.7, 0.95)


@needs_real
def test_the_robots_stick_wedges_read_as_a_curled_hand(real_run):
    """Which of the robot's 13 stick views its hand-trained network selects for draw: the
    7 horizontal ones (the shaft across the image, a wedge whose wide end, the fist, is
    left: nu30 > 0) with every object view, the 6 vertical ones with none. That is the
    stick's 0.54 against the 0 of 20 draws it made, and why silhouettes like the robot's
    put a stick's draw selection near 0.54 whatever it measured
    (studies/oracle_views.py)."""
    data = learning_data(real_run, write_cache=False)
    net = trained_network(real_run, "hand_100", data.hand, None)
    views = load_views(real_run)
    stick = shape_views(views, "stick")[1]
    share = view_selection(net, stick, object_views(views, "tool"), "draw")
    col = NETWORK_DESCRIPTORS.index
    across = stick[:, col("nu20")] > stick[:, col("nu02")]
    assert across.sum() == 7
    assert np.all(stick[across, col("nu30")] > 0.08)  # every horizontal one wide at the left
    assert np.all(share[across] == 1.0) and np.all(share[~across] == 0.0)
    assert share.mean() == pytest.approx(7 / 13)
    assert np.all(stick[:, col("squareness")] < 0.6)  # wedges, all 13 (a rectangle is 1)


@needs_real
def test_real_robot_within_itself(real_run):
    r = transfer_runs(real_run, real_run)
    assert r.reference == r.accuracy  # the same rows: A's networks are B's
    assert r.accuracy["hand_hand"] == pytest.approx(0.697, abs=0.005)
    assert r.accuracy["tool_tool"] == pytest.approx(0.569, abs=0.005)
    base = r.baseline_action_only
    assert base["hand_hand"] == pytest.approx(0.683, abs=0.005)
    assert base["tool_tool"] == pytest.approx(0.541, abs=0.005)
    assert base["hand_tool"] == pytest.approx(0.507, abs=0.005)


# --- the learning settings in the experiment config -------------------------------------

_CAMPAIGN = """
[campaign]
manipulators = ["straight", "arched", "stick", "rake"]
objects = ["pear"]
actions = ["tapFromRight", "tapFromLeft", "draw", "push"]
repetitions = 2
"""


def test_learning_section_defaults_and_validation():
    from icub_aff_sim.config import LearningConfig, parse_config
    from icub_aff_sim.core.errors import ConfigError

    plain = parse_config(_CAMPAIGN)
    assert plain.learning == LearningConfig()
    assert (plain.learning.hand_effect_noise, plain.learning.tool_effect_noise,
            plain.learning.seed, plain.learning.train_fraction, plain.learning.components,
            plain.learning.bins, plain.learning.effect_edges) == (
        0.02, 0.0, 0, 0.8, 2, 2, (-0.06, -0.025, 0.025, 0.06))  # the paper's
    tuned = parse_config(_CAMPAIGN + "[learning]\nseed = 4\nhand_effect_noise = 0\ncomponents = 3\n")
    assert tuned.learning.seed == 4 and tuned.learning.hand_effect_noise == 0.0
    assert tuned.learning.network_args()["n_components"] == 3
    assert tuned.digest() == plain.digest()  # the trials are the same experiment
    assert tuned.as_dict()["learning"]["seed"] == 4
    for line, message in (("bins = 1", "bins must be at least 2"),
                          ("train_fraction = 1.0", "train_fraction must be a number in [0, 1)"),
                          ("effect_edges = [0.1, 0.0, 0.2, 0.3]", "effect_edges must be 4 increasing"),
                          ("components = 13", "components must be at most 12"),
                          ("hand_effect_noise = -0.1", "hand_effect_noise must be a number"),
                          ("noise = 0.1", "unknown key(s) noise")):
        with pytest.raises(ConfigError, match=re.escape(message)):
            parse_config(_CAMPAIGN + f"[learning]\n{line}\n", "x.toml")


def test_evaluate_reads_the_runs_learning_settings_and_records_overrides(pair, tmp_path, capsys):
    import shutil

    b = shutil.copytree(pair[1], tmp_path / "robot")
    (b / "config.toml").write_text(_CAMPAIGN + "[learning]\nseed = 3\nhand_effect_noise = 0.0\n")
    m = evaluate_run(b)
    s = m.settings
    assert (s.seed, s.hand_effect_noise, s.overridden) == (3, 0.0, {})
    assert s.source.endswith("config.toml [learning]")
    assert m.to_json()["settings"]["from"] == s.source
    assert main(["evaluate", str(b), "--seed", "5", "--train-fraction", "0.5", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)["settings"]
    assert (s["seed"], s["train_fraction"], s["hand_effect_noise"]) == (5, 0.5, 0.0)
    assert s["overridden"] == {"seed": 5, "train_fraction": 0.5}
    saved = json.loads((b / "report" / "metrics.json").read_text())
    assert saved["settings"]["overridden"] == {"seed": 5, "train_fraction": 0.5}
    assert saved["experiments"]["hand_hand"]["train_rows"] == 18 * 12 // 2
    # a run without a config (an import) learns with the paper's values
    plain = shutil.copytree(pair[1], tmp_path / "plain")
    assert evaluate_run(plain).settings.source.startswith("the paper's values")
    assert main(["evaluate", str(b), "--train-fraction", "1.5"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--train-fraction must be a number in [0, 1), got 1.5" in err
