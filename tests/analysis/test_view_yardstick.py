"""The tool views' yardstick: a run's trials with its own tool views and with the robot's.

On synthetic runs in the published format (tests/synthetic.py), and on the real robot's
dataset when it is beside the checkout (skipped otherwise).
"""

import shutil

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pytest

from icub_aff_sim.analysis.report import view_yardstick_section, view_yardstick_text
from icub_aff_sim.core.errors import ConfigError, DatasetError
from icub_aff_sim.learning.experiments import evaluate_run
from icub_aff_sim.learning.rows import load_views
from icub_aff_sim.learning.view_swap import swap_views, view_yardstick
from icub_aff_sim.storage.published import import_published
from icub_aff_sim.storage.rundir import RunDir
from icub_aff_sim.storage.schema import VIEW_SET_COLUMN
from icub_aff_sim.storage.tables import write_views
from layout2016 import real_dataset
from synthetic import write_synthetic_published

TOOLS = ("stick", "rake", "hook")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """(a run of trials and views, the real robot's run): two imports of synthetic data
    of other seeds, so their tool views differ."""
    root = tmp_path_factory.mktemp("yardstick")
    sim = import_published(write_synthetic_published(root / "sim-src", seed=1, reps=2,
                                                     same_object_views=True), root / "sim")
    real = import_published(write_synthetic_published(root / "real-src", seed=0, reps=1,
                                                      same_object_views=True), root / "real")
    assert sim.tool_trials and real.tool_trials
    return root / "sim", root / "real"


def _renamed(views: pa.Table, shape: str, as_shape: str) -> pa.Table:
    """``views`` with ``as_shape``'s rows replaced by ``shape``'s, renamed."""
    rows = views.filter(pc.equal(views.column("shape"), shape))
    rows = rows.set_column(0, "shape", pa.array([as_shape] * rows.num_rows, pa.string()))
    return swap_views(views, rows, [as_shape])


def test_the_swap_replaces_only_the_shapes_named(runs):
    sim, real = (load_views(r) for r in runs)
    mixed = swap_views(sim, real, TOOLS)
    assert mixed.schema == sim.schema and mixed.num_rows == sim.num_rows
    for shape in set(sim.column("shape").to_pylist()):
        source = real if shape in TOOLS else sim
        want = source.filter(pc.equal(source.column("shape"), shape)).sort_by("view")
        got = mixed.filter(pc.equal(mixed.column("shape"), shape)).sort_by("view")
        assert got.equals(want.cast(sim.schema)), shape
    with pytest.raises(DatasetError, match="no views of lemon"):
        swap_views(sim, real, ["lemon"])


def test_a_view_set_column_is_kept_and_tools_count_for_both_sets(runs):
    sim, real = (load_views(r) for r in runs)
    split = real.append_column(VIEW_SET_COLUMN, pa.array(["tool"] * real.num_rows, pa.string()))
    mixed = swap_views(sim, split, ["stick"])
    sets = dict(zip(mixed.column("shape").to_pylist(), mixed.column(VIEW_SET_COLUMN).to_pylist(),
                    strict=True))
    assert sets["stick"] == "tool" and sets["straight"] == ""


def test_the_yardstick_is_what_evaluate_reads_with_each_set_of_views(runs, tmp_path):
    """Per seed, 'ours' is the evaluation of the run itself and 'robot_views' that of a
    copy of the run whose tool views are the robot's: the HT strict selection and the HT
    accuracy on the tools, averaged over the seeds."""
    sim, real = runs
    result = view_yardstick(sim, real, seeds=(0, 3))
    copy = tmp_path / "swapped"
    shutil.copytree(sim, copy, ignore=shutil.ignore_patterns("views", "models", "affordances*"))
    write_views(swap_views(load_views(sim), load_views(real), TOOLS), RunDir(copy).views_dir)
    for variant, run in (("ours", sim), ("robot_views", copy)):
        metrics = [evaluate_run(run, seed=s) for s in (0, 3)]
        for action, by_tool in result.selection[variant].items():
            for tool, share in by_tool.items():
                assert share == pytest.approx(np.mean([m.selection["hand_tool"][action][tool]
                                                       for m in metrics]), abs=1e-12)
        assert result.accuracy_hand_tool[variant] == pytest.approx(
            np.mean([m.accuracy["hand_tool"] for m in metrics]), abs=1e-12)
    assert result.to_json()["seeds"] == [0, 3]
    assert set(result.to_json()) == {"selection", "accuracy_hand_tool", "seeds"}


def test_the_robots_views_of_a_curled_stick_make_the_network_select_it_for_draw(runs, tmp_path):
    """The robot's stick seen as a curled hand (the views of the arched posture the
    network learnt from, which draws) is selected for draw where our straight-looking
    stick is not: the yardstick shows it."""
    sim, real = runs
    curled = tmp_path / "real"
    shutil.copytree(real, curled)
    arched = _renamed(load_views(sim), "arched", "stick")
    write_views(swap_views(load_views(real), arched, ["stick"]), RunDir(curled).views_dir)
    result = view_yardstick(sim, curled, seeds=(0,))
    ours, theirs = result.selection["ours"]["draw"], result.selection["robot_views"]["draw"]
    # the arched posture's own draws reach the strict bins in about a third of the queries
    assert ours["stick"] < 0.05 and theirs["stick"] > 0.25
    assert result.draw_gap("stick") > 0.25 and not result.within
    # the other tools' views are the robot's too, and much like ours
    assert abs(ours["rake"] - theirs["rake"]) < 0.15
    text = view_yardstick_text(result)
    assert "| draw | stick |" in text and "(OUTSIDE)" in text
    assert "do not yet make the network choose as the robot's do" in text


def test_a_run_against_its_own_views_stands_in_for_them(runs):
    sim, _ = runs
    result = view_yardstick(sim, sim, seeds=(0, 1))
    assert result.selection["ours"] == result.selection["robot_views"]
    assert result.accuracy_hand_tool["ours"] == result.accuracy_hand_tool["robot_views"]
    assert result.within and result.accuracy_gap == 0.0
    section = view_yardstick_section(result)
    assert section[0] == "## Our tool views against the robot's"
    assert any("make the network choose as the robot's do." in line for line in section)


def test_bad_inputs_are_refused(runs, tmp_path):
    sim, real = runs
    with pytest.raises(ConfigError, match="does not exist"):
        view_yardstick(sim, tmp_path / "nothing")
    campaign = tmp_path / "campaign"
    shutil.copytree(real, campaign)
    manifest = campaign / "manifest.json"
    manifest.write_text(manifest.read_text().replace('"kind": "published"', '"kind": "campaign"'))
    with pytest.raises(ConfigError, match="is a simulated run"):
        view_yardstick(sim, campaign)
    viewless = tmp_path / "viewless"
    shutil.copytree(sim, viewless, ignore=shutil.ignore_patterns("views"))
    with pytest.raises(DatasetError, match="has no views table"):
        view_yardstick(viewless, real)
    with pytest.raises(ConfigError, match="at least one learning seed"):
        view_yardstick(sim, real, seeds=())


@pytest.mark.skipif(real_dataset() is None, reason="the published dataset is not beside the checkout")
def test_the_robots_own_pipeline_selects_the_stick_for_draw_at_054(tmp_path):
    """docs/reference.md section 7: the robot's HT network selects the stick for draw at
    0.54 (7 of 13 views), the hook and the rake at 1; so does ours on the robot's run."""
    real = tmp_path / "real"
    import_published(real_dataset(), real)
    result = view_yardstick(real, real, seeds=(0, 1))
    draw = result.selection["robot_views"]["draw"]
    assert draw["stick"] == pytest.approx(7 / 13)
    assert draw["hook"] == 1.0 and draw["rake"] == 1.0
    assert 0.48 < result.accuracy_hand_tool["robot_views"] < 0.53
