"""The learning commands: import-published, export-published, evaluate, predict, select, regress.

The regression test compares a small deterministic synthetic run with the golden file
tests/data/regress_synthetic.json (rewrite it, after checking the change is intended,
with: icub-aff-sim regress RUN --golden tests/data/regress_synthetic.json --update).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from icub_aff_sim.cli import main
from synthetic import write_synthetic_published

GOLDEN = Path(__file__).parents[1] / "data" / "regress_synthetic.json"


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    root = tmp_path_factory.mktemp("cli")
    return write_synthetic_published(root / "src", seed=0, reps=2), root


@pytest.fixture(scope="module")
def run(folders):
    src, root = folders
    assert main(["import-published", str(src), "--out", str(root / "run")]) == 0
    return root / "run"


def _one_line_error(capsys, message: str) -> None:
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and message in err, err


def test_import_published_reports_what_it_wrote(folders, capsys):
    src, root = folders
    assert main(["import-published", str(src), "--out", str(root / "fresh")]) == 0
    out = capsys.readouterr().out
    assert "imported 48 hand trials and 48 tool trials" in out and "straight 15" in out
    assert (root / "fresh" / "manifest.json").exists()


def test_import_published_refuses_another_run(folders, run, capsys, tmp_path):
    other = write_synthetic_published(tmp_path / "other", seed=9, reps=1)
    assert main(["import-published", str(other), "--out", str(run)]) == 2
    _one_line_error(capsys, "already holds an import of other files")


def test_import_published_malformed_line(tmp_path, capsys):
    src = write_synthetic_published(tmp_path / "src", reps=1, tools=False)
    path = src / "cont_eff_noheader.txt"
    lines = path.read_text().splitlines()
    lines[2] = "1 4 draw 0.1"
    path.write_text("\n".join(lines) + "\n")
    assert main(["import-published", str(src), "--out", str(tmp_path / "run")]) == 2
    _one_line_error(capsys, "cont_eff_noheader.txt:3: expected 11 fields")


def test_export_published(run, capsys, tmp_path):
    assert main(["export-published", str(run)]) == 0  # into RUN/published
    assert main(["export-published", str(run)]) == 0  # ours: rewritten
    assert "u, v pixel columns written as 0" in capsys.readouterr().out
    assert (run / "published" / "tool_cont_eff_noheader.txt").exists()
    out = tmp_path / "pub"
    assert main(["export-published", str(run), "--out", str(out)]) == 0
    assert main(["export-published", str(run), "--out", str(out)]) == 2
    _one_line_error(capsys, "refusing to overwrite")
    assert main(["export-published", str(run), "--out", str(out), "--force"]) == 0


def test_evaluate_prints_tables_beside_the_paper_and_writes_metrics(run, capsys):
    assert main(["evaluate", str(run)]) == 0
    out = capsys.readouterr().out
    row = re.search(r"\| 80% hand / 20% hand \| ([\d.]+)% \| ([\d.]+)% \| 72\.0% \|", out)
    assert row and float(row.group(1)) > 50.0
    assert "| draw | rake |" in out and "generous" in out
    metrics = json.loads((run / "report" / "metrics.json").read_text())
    assert metrics["accuracy"]["hand_hand"] == pytest.approx(float(row.group(1)) / 100, abs=5e-4)
    assert main(["evaluate", str(run), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["accuracy"] == metrics["accuracy"]
    assert data["selection"]["hand_tool"]["draw"]["rake"] > data["selection"]["hand_tool"][
        "draw"]["stick"]


def test_predict_prints_the_posterior_with_bin_edges(run, capsys):
    argv = ["predict", str(run), "--manipulator", "rake", "--object", "pear", "--action", "draw"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "p(EffectX, EffectY | rake, pear, draw)" in out and "hand_100" in out
    assert "[-0.06, -0.025)" in out and ">= 0.06" in out
    assert main([*argv, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    p = np.asarray(data["posterior"])
    assert p.shape == (5, 5) and p.sum() == pytest.approx(1.0)
    assert data["views"] == [13, 12] and data["effect_edges"] == [-0.06, -0.025, 0.025, 0.06]
    assert sum(data["p_effect_x"][3:]) > 0.5  # the rake draws, by what the hands taught
    assert main([*argv, "--train", "tool", "--json"]) == 0
    tool = json.loads(capsys.readouterr().out)
    assert tool["network"] == "models/tool_100.json" and sum(tool["p_effect_x"][3:]) > 0.6


def test_select_ranks_the_rake_first_for_draw(run, capsys):
    assert main(["select", str(run), "--action", "draw"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[2].split()[:2] == ["1", "rake"] and lines[-1].split()[1] == "stick"
    assert main(["select", str(run), "--action", "draw", "--object", "ylego", "--train", "tool"]) == 0
    out = capsys.readouterr().out
    assert "of ylego" in out and "tool_100" in out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["predict", "{run}", "--manipulator", "spoon", "--object", "pear", "--action", "draw"],
         "unknown manipulator 'spoon'"),
        (["predict", "{run}", "--manipulator", "rake", "--object", "pear", "--action", "pull"],
         "unknown action 'pull'"),
        (["select", "{run}", "--action", "draw", "--object", "cup"], "unknown object 'cup'"),
        (["evaluate", "{missing}"], "does not exist"),
        (["regress", "{run}", "--golden", "{missing}/golden.json"], "create it with --update"),
        (["import-published", "{missing}", "--out", "{missing}/run"], "does not exist"),
    ],
)
def test_errors_are_one_line_and_exit_2(run, tmp_path, capsys, argv, message):
    argv = [a.format(run=run, missing=tmp_path / "missing") for a in argv]
    assert main(argv) == 2
    _one_line_error(capsys, message)


def test_regress_against_the_committed_golden_file(run, capsys, tmp_path):
    """A change of what the network predicts on this pinned synthetic run is caught."""
    assert main(["regress", str(run), "--golden", str(GOLDEN)]) == 0, capsys.readouterr().out
    assert "all 96 predictions match" in capsys.readouterr().out

    golden = json.loads(GOLDEN.read_text())
    key = "hand_100/rake/pear/draw"
    golden["predictions"][key]["bins"] = [0, 0]
    golden["predictions"]["tool_100/stick/ylego/push"]["posterior"][0][0] += 0.01
    del golden["predictions"]["hand_100/bent/pear/push"]
    changed = tmp_path / "changed.json"
    changed.write_text(json.dumps(golden))
    assert main(["regress", str(run), "--golden", str(changed)]) == 1
    out = capsys.readouterr().out
    assert out.startswith(f"3 changes against {changed}")
    assert f"{key}: bins (x, y) (0, 0) -> " in out
    assert "tool_100/stick/ylego/push: posterior changed, max |dP| 0.01" in out
    assert "hand_100/bent/pear/push: new query" in out
    # a looser tolerance accepts the small posterior change, not the bins
    assert main(["regress", str(run), "--golden", str(changed), "--tolerance", "0.05"]) == 1
    assert capsys.readouterr().out.startswith("2 changes")
    assert main(["regress", str(run), "--golden", str(changed), "--update"]) == 0
    assert json.loads(changed.read_text()) == json.loads(GOLDEN.read_text())
    # other settings are a change too
    assert main(["regress", str(run), "--golden", str(GOLDEN), "--hand-noise", "0"]) == 1
    assert "setting hand_effect_noise: 0.02 -> 0.0" in capsys.readouterr().out
