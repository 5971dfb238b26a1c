"""`icub-aff-sim fidelity RUN --against-views REAL`: the tool views' yardstick on the
command line, its JSON and its one-line refusals (synthetic runs, tests/synthetic.py)."""

import json
import shutil

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest

from icub_aff_sim.cli import main
from icub_aff_sim.learning.view_swap import view_yardstick
from icub_aff_sim.storage.published import import_published
from synthetic import write_synthetic_published


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("yardstick-cli")
    import_published(write_synthetic_published(root / "sim-src", seed=1, reps=1), root / "sim")
    import_published(write_synthetic_published(root / "real-src", seed=0, reps=1), root / "real")
    return root / "sim", root / "real"


def test_json_is_the_selection_and_accuracy_with_each_set_of_views(runs, capsys):
    sim, real = runs
    assert main(["fidelity", str(sim), "--against-views", str(real), "--json", "--seeds", "2"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"selection", "accuracy_hand_tool", "seeds"}
    assert out["seeds"] == [0, 1]
    assert set(out["selection"]) == set(out["accuracy_hand_tool"]) == {"ours", "robot_views"}
    expected = view_yardstick(sim, real, seeds=(0, 1))
    for variant in ("ours", "robot_views"):
        assert set(out["selection"][variant]) == {"tapFromRight", "tapFromLeft", "draw", "push"}
        assert set(out["selection"][variant]["draw"]) == {"stick", "hook", "rake"}
        assert out["selection"][variant] == expected.selection[variant]
        assert 0.0 < out["accuracy_hand_tool"][variant] < 1.0
    # synthetic tool views of other seeds: the network reads them apart, not alike
    assert out["accuracy_hand_tool"]["ours"] != out["accuracy_hand_tool"]["robot_views"]


def test_the_default_is_learning_seeds_0_to_4_and_the_text_is_a_table(runs, capsys):
    sim, real = runs
    assert main(["fidelity", str(sim), "--against-views", str(real)]) == 0
    out = capsys.readouterr().out
    assert "Tool views against the robot's" in out
    assert "mean over learning seeds 0, 1, 2, 3, 4" in out
    assert "| action | tool | our views | robot's views | ours - robot's |" in out
    assert sum(line.startswith("| draw |") for line in out.splitlines()) == 3
    assert "Hand-trained accuracy on the tool rows: ours " in out


@pytest.mark.parametrize("args, says", [
    (["--json"], "--json goes with --against-views"),
    (["--seeds", "3"], "--seeds goes with --against-views"),
    (["--against-views", "{real}", "--seeds", "0"], "--seeds must be within 1..100"),
    (["--against-views", "{missing}"], "does not exist"),
    (["--against-views", "{campaign}"], "is a simulated run (campaign), not an imported real one"),
    (["--against-views", "{real}", "RUN=viewless"], "has no views table"),
    (["--against-views", "{real}", "RUN=none"], "--against-views measures RUN's tool views"),
    (["--against-views", "{real}", "RUN=handless"], "needs ok trials of hands and of tools"),
])
def test_bad_input_is_one_line_and_exit_2(runs, tmp_path, capsys, args, says):
    sim, real = runs
    campaign = tmp_path / "campaign"
    shutil.copytree(real, campaign)
    manifest = campaign / "manifest.json"
    manifest.write_text(manifest.read_text().replace('"kind": "published"', '"kind": "campaign"'))
    viewless = tmp_path / "viewless"
    shutil.copytree(sim, viewless, ignore=shutil.ignore_patterns("views"))
    handless = tmp_path / "handless"
    import_published(write_synthetic_published(tmp_path / "tools-only", seed=2, reps=1),
                     handless)
    for part in (handless / "trials").iterdir():  # keep the tool trials only
        table = pq.read_table(part)
        pq.write_table(table.filter(pc.is_in(table.column("manipulator"),
                                             pa.array(["stick", "hook", "rake"]))), part)
    run = {"RUN=viewless": viewless, "RUN=none": None, "RUN=handless": handless}
    given = [a for a in args if not a.startswith("RUN=")]
    chosen = next((run[a] for a in args if a.startswith("RUN=")), sim)
    given = [a.format(real=real, missing=tmp_path / "missing", campaign=campaign) for a in given]
    argv = ["fidelity", *([] if chosen is None else [str(chosen)]), *given]
    if chosen is None:
        argv += ["--views", str(sim)]
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and "\n" not in err.strip() and says in err
