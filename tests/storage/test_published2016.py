"""The 2016 tool dataset's layout: import (rows with or without their names), export and
import back, the 2016 descriptors kept apart from the paper's 13, and refusals.

The synthetic folders come from tests/synthetic.py's tool file; the real ones from the
published 2017 tool file's pear and ylego rows (skipped when the dataset is absent).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from icub_aff_sim.cli import main
from icub_aff_sim.core.errors import DatasetError
from icub_aff_sim.learning.rows import load_views
from icub_aff_sim.storage.published import import_published
from icub_aff_sim.storage.published2016 import (
    DESC_2016_COLUMNS,
    import_any_published,
    read_views2016,
)
from icub_aff_sim.storage.published_export import export_published_2016
from icub_aff_sim.storage.rundir import RunDir
from layout2016 import (
    known_descriptor_lines,
    real_dataset,
    tools2016_descriptors,
    write_2016_layout,
)
from synthetic import write_synthetic_published

CELL_COLUMNS = ("manipulator", "object", "action", "init_x", "init_y", "final_x", "final_y")


def _trials(run: Path, kind: str | None = None) -> list[tuple]:
    """(manipulator, object, action, initial and final positions) of the run's trials,
    sorted (the 2016 layout orders them by folder, the 2017 file by line)."""
    rows = RunDir(run).trials().to_pylist()
    if kind == "tool":
        rows = [r for r in rows if r["manipulator"] in ("stick", "rake", "hook")]
    return sorted(tuple(r[c] for c in CELL_COLUMNS) for r in rows)


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    """(2017 folder, its import, 2016 folder of its tool rows with the 2017 tool views)."""
    root = tmp_path_factory.mktemp("layout2016")
    src = write_synthetic_published(root / "src", reps=2)
    import_published(src, root / "run2017")
    cells = write_2016_layout(src / "tool_cont_eff_noheader.txt", root / "in2016",
                              desc_file=src / "tool_cont_desc_noheader.txt")
    return src, root / "run2017", root / "in2016", cells


def test_a_2016_folder_imports_the_tool_trials_of_the_2017_file(synthetic, tmp_path):
    _, run2017, in2016, cells = synthetic
    summary = import_any_published(in2016, tmp_path / "run")
    assert summary.layout == "2016" and (summary.hand_trials, summary.tool_trials) == (0, 48)
    assert len(cells) == 3 * 2 * 4
    assert _trials(tmp_path / "run") == _trials(run2017, "tool")
    rows = RunDir(tmp_path / "run").trials().to_pylist()
    assert rows[0]["trial_id"] == "pub-2016-0001"
    assert (rows[0]["manipulator"], rows[0]["object"], rows[0]["action"]) == (
        "stick", "pear", "tapFromRight")  # folders in core.names' order
    assert [r["repetition"] for r in rows[:3]] == [0, 1, 0]
    assert all(r["dx"] == r["final_x"] - r["init_x"] for r in rows)
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert manifest["source"]["layout"] == "2016" and manifest["trials"] == 48
    assert "stick/pear/draw/effData.txt" in manifest["source"]["files"]
    # the 2017 tool views beside the folders are the run's views: the learning can use them
    views = load_views(tmp_path / "run").column("shape").to_pylist()
    assert views.count("rake") == 13 and views.count("pear") == 12 and "straight" not in views


def test_rows_of_eight_numbers_take_their_names_from_the_folder(synthetic, tmp_path):
    src, run2017, _, _ = synthetic
    write_2016_layout(src / "tool_cont_eff_noheader.txt", tmp_path / "short", short=True)
    first = (tmp_path / "short" / "hook" / "ylego" / "push" / "effData.txt").read_text()
    assert len(first.splitlines()[0].split()) == 8
    import_any_published(tmp_path / "short", tmp_path / "run")
    assert _trials(tmp_path / "run") == _trials(run2017, "tool")


def test_export_2016_then_import_gives_back_the_same_rows(synthetic, tmp_path):
    _, run2017, in2016, _ = synthetic
    import_any_published(in2016, tmp_path / "run")
    summary = export_published_2016(RunDir(tmp_path / "run"), tmp_path / "out")
    assert summary.tool_trials == 48 and len(summary.files) == 24
    assert any("no descData.txt written" in n for n in summary.notes)
    row = (tmp_path / "out" / "rake" / "pear" / "draw" / "effData.txt").read_text().split("\n")[0]
    assert row.split()[:3] == ["rake", "pear", "3"] and len(row.split()) == 11
    import_any_published(tmp_path / "out", tmp_path / "back")
    a, b = RunDir(tmp_path / "run").trials(), RunDir(tmp_path / "back").trials()
    for c in (*CELL_COLUMNS, "dx", "dy", "trial_id", "repetition"):
        assert a.column(c).to_pylist() == b.column(c).to_pylist(), c
    with pytest.raises(DatasetError, match="refusing to overwrite"):
        export_published_2016(RunDir(tmp_path / "run"), tmp_path / "out")
    # a 2017 import's hand trials are left out, its tool trials written
    s = export_published_2016(RunDir(run2017), tmp_path / "from2017")
    assert s.tool_trials == 48 and any("96" not in n and "straight" in n for n in s.notes)


def test_the_2016_descriptors_stay_apart_from_the_paper_views(synthetic, tmp_path):
    src, _, _, _ = synthetic
    folder = tmp_path / "in"
    write_2016_layout(src / "tool_cont_eff_noheader.txt", folder)
    names = ["stick", "rake", "hook", "pear", "ylego"]
    lines = [" ".join(["desc", n, *(f"{0.5 + i + 0.001 * k:.3f}"
                                    for k in range(len(DESC_2016_COLUMNS)))])
             for i, n in enumerate(names * 2)]
    (folder / "descData.txt").write_text("\n".join(lines) + "\n")
    summary = import_any_published(folder, tmp_path / "run")
    assert summary.views == {} and summary.views2016 == dict.fromkeys(names, 2)
    run = RunDir(tmp_path / "run")
    assert not run.views_table.exists()  # no 2017-descriptor view without a 2017 file
    with pytest.raises(DatasetError, match="has no views table"):
        load_views(run)
    table = read_views2016(run.views2016_table)
    assert table.num_rows == 10 and table.column_names[2:] == list(DESC_2016_COLUMNS)
    assert table.column("view").to_pylist() == [0] * 5 + [1] * 5
    assert table.column("objDesc.roi_x").to_pylist()[:2] == [0.5, 1.5]
    export_published_2016(run, tmp_path / "out")
    back = (tmp_path / "out" / "descData.txt").read_text().splitlines()
    assert [ln.split()[:2] for ln in back] == [["desc", n] for n in names * 2]
    assert [float(v) for v in back[0].split()[2:]] == [float(v) for v in lines[0].split()[2:]]


def _cell(folder: Path, path: str, text: str) -> None:
    (folder / path).parent.mkdir(parents=True, exist_ok=True)
    (folder / path).write_text(text)


ROW = "-0.45 -0.2 100 100 -0.40 -0.21 110 100"


@pytest.mark.parametrize("path, text, message", [
    ("rakee/pear/draw/effData.txt", ROW, "rakee/pear/draw/effData.txt: unknown tool folder "
     "'rakee'; known tools: stick, rake, hook"),
    ("rake/pearr/draw/effData.txt", ROW, "unknown object folder 'pearr'; known objects: pear,"),
    ("rake/pear/pull/effData.txt", ROW, "unknown action folder 'pull'; known actions: "
     "tapFromRight, tapFromLeft, draw, push"),
    ("rake/pear/effData.txt", ROW, "rake/pear/effData.txt: expected <tool>/<object>/<action>/"
     "effData.txt, 3 folders deep"),
    ("rake/pear/draw/effData.txt", ROW + "\n-0.45 -0.2 100 100 -0.40",
     "rake/pear/draw/effData.txt:2: expected 11 fields `tool object action initX"),
    ("rake/pear/draw/effData.txt", "-0.45 -0.2 100 100 -0.40 nan 110 100",
     "rake/pear/draw/effData.txt:1: expected 11 fields `tool object action initX initY initU "
     "initV finalX finalY finalU finalV` or the 8 numbers alone, got 'nan' as finalY"),
    ("rake/pear/draw/effData.txt", "hook pear 3 " + ROW,
     "rake/pear/draw/effData.txt:1: the row's tool is hook, its folder's rake"),
    ("rake/pear/draw/effData.txt", "10 7 3 " + ROW,
     "rake/pear/draw/effData.txt:1: the row's object is ylego, its folder's pear"),
    ("rake/pear/draw/effData.txt", "rake pear push " + ROW,
     "rake/pear/draw/effData.txt:1: the row's action is push, its folder's draw"),
    ("rake/pear/draw/effData.txt", "rake pear 3 " + ROW + "\n\n", None),
    ("rake/pear/draw/effData.txt", "\n\n", "rake/pear/draw/effData.txt is empty: expected one "
     "trial per line"),
    ("descData.txt", "desc pear 1 2 3", "descData.txt:1: expected `desc objectName` and 48 "
     "numbers"),
    ("descData.txt", "desc banana " + " ".join(["1"] * 48), "descData.txt:1: unknown shape "
     "'banana'; known shapes: stick, rake, hook, pear"),
])
def test_a_malformed_folder_is_refused_and_nothing_written(tmp_path, path, text, message):
    folder = tmp_path / "in"
    _cell(folder, "stick/ylego/push/effData.txt", "stick ylego push " + ROW + "\n")
    _cell(folder, path, text)
    if message is None:  # the well-formed row of the list: imported
        assert import_any_published(folder, tmp_path / "run").tool_trials == 2
        return
    with pytest.raises(DatasetError, match=re.escape(message)):
        import_any_published(folder, tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_a_folder_of_neither_or_both_layouts_is_one_line_exit_2(tmp_path, capsys):
    (tmp_path / "neither" / "photos").mkdir(parents=True)
    assert main(["import-published", str(tmp_path / "neither"), "--out",
                 str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is neither a 2017 published folder" in err[0]
    both = write_synthetic_published(tmp_path / "both", reps=1)
    _cell(both, "rake/pear/draw/effData.txt", ROW)
    assert main(["import-published", str(both), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "say which with --format 2017 or --format 2016" in err[0]
    _cell(tmp_path / "bad", "rake/pear/push/effData.txt", "rake pear draw " + ROW)
    assert main(["import-published", str(tmp_path / "bad"), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "effData.txt:1: the row's action is draw" in err[0]
    assert not (tmp_path / "run").exists()
    assert main(["import-published", str(both), "--format", "2016", "--out",
                 str(tmp_path / "run")]) == 0
    assert "1 tool trials" in capsys.readouterr().out and (tmp_path / "run").is_dir()


# --- the real pear and ylego rows -------------------------------------------------------

REAL = real_dataset()
needs_real = pytest.mark.skipif(REAL is None, reason=(
    "the published dataset is not beside the checkout (../shared/datasets/"
    "hand-posture-affordances, or set ICUB_AFF_SIM_REAL_DATA)"))


@needs_real
def test_the_real_tool_rows_in_the_2016_layout_equal_the_2017_import(tmp_path):
    import_published(REAL, tmp_path / "run2017")
    write_2016_layout(REAL / "tool_exp.txt", tmp_path / "in2016",
                      desc_file=REAL / "tool_cont_desc_noheader.txt")
    descriptors = tools2016_descriptors()
    kept = known_descriptor_lines(descriptors, tmp_path / "in2016") if descriptors else 0
    summary = import_any_published(tmp_path / "in2016", tmp_path / "run2016")
    assert summary.tool_trials == 243
    assert _trials(tmp_path / "run2016") == _trials(tmp_path / "run2017", "tool")
    if descriptors:
        assert kept >= 80 and sum(summary.views2016.values()) == kept
        assert summary.views2016["rake"] == summary.views2016["pear"] == 10
    export_published_2016(RunDir(tmp_path / "run2016"), tmp_path / "out")
    import_any_published(tmp_path / "out", tmp_path / "back")
    a, b = RunDir(tmp_path / "run2016").trials(), RunDir(tmp_path / "back").trials()
    for c in (*CELL_COLUMNS, "dx", "dy"):
        assert a.column(c).to_pylist() == b.column(c).to_pylist(), c
    if descriptors:
        va = read_views2016(RunDir(tmp_path / "run2016").views2016_table)
        vb = read_views2016(RunDir(tmp_path / "back").views2016_table)
        assert va.equals(vb)
