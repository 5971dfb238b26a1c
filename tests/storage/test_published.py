"""The published plain-text format: import, export, round trip, refusals; the affordance
table written and read back.

The synthetic dataset they read is tests/synthetic.py's.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest

from icub_aff_sim.core.errors import DatasetError
from icub_aff_sim.core.names import DESCRIPTORS, NETWORK_DESCRIPTORS
from icub_aff_sim.learning.expansion import expand_affordances
from icub_aff_sim.storage.published import import_published
from icub_aff_sim.storage.published_export import export_published
from icub_aff_sim.storage.schema import (
    VIEW_SET_COLUMN,
    read_views,
    trials_table,
    views_table,
    write_part,
)
from icub_aff_sim.storage.tables import (
    read_affordances,
    read_trials,
    write_affordances,
    write_views,
)
from synthetic import write_synthetic_published

# --- import -------------------------------------------------------------------------

def test_import_writes_trials_views_and_manifest(imported):
    src, run, summary = imported
    assert (summary.hand_trials, summary.tool_trials) == (3 * 2 * 4 * 2, 3 * 2 * 4 * 2)
    trials = read_trials(run)
    assert trials.num_rows == 96
    rows = trials.to_pylist()
    assert rows[0]["trial_id"] == "pub-hand-0001" and rows[-1]["trial_id"] == "pub-tool-0048"
    assert {r["status"] for r in rows} == {"ok"} and {r["seed"] for r in rows} == {0}
    assert all(r["touched"] for r in rows)
    assert all(math.isnan(r["mass"]) and math.isnan(r["object_yaw"]) for r in rows)
    # first line of the hand effect file, read back: dx = finalX - initX
    first = (src / "cont_eff_noheader.txt").read_text().splitlines()[0].split()
    assert rows[0]["manipulator"] == "straight" and rows[0]["object"] == "pear"
    assert rows[0]["action"] == first[2] == "tapFromRight"
    assert rows[0]["dx"] == pytest.approx(float(first[7]) - float(first[3]), abs=1e-12)
    assert rows[0]["dy"] == pytest.approx(float(first[8]) - float(first[4]), abs=1e-12)
    assert [r["repetition"] for r in rows[:3]] == [0, 1, 0]
    assert {r["manipulator"] for r in rows if r["trial_id"].startswith("pub-tool")} == {
        "stick", "hook", "rake"}

    views = read_views(run / "views" / "views.parquet")
    counts = dict(zip(*np.unique(views.column("shape").to_pylist(), return_counts=True),
                      strict=True))
    assert counts == {"straight": 15, "arched": 15, "bent": 13, "stick": 13, "hook": 13,
                      "rake": 13, "pear": 24, "ylego": 24}
    assert set(views.column("convexity_defects").to_pylist()) == {0.0}
    straight = views.filter(pa.compute.equal(views.column("shape"), "straight"))
    assert straight.column("view").to_pylist() == list(range(15))
    first_desc = (src / "cont_desc_noheader.txt").read_text().split("\n")[0].split()
    assert [straight.column(d)[0].as_py() for d in NETWORK_DESCRIPTORS] == [
        float(v) for v in first_desc[1:]]
    # the two files describe pear with different views: each keeps its view set
    pear = views.filter(pa.compute.equal(views.column("shape"), "pear")).to_pylist()
    assert [r[VIEW_SET_COLUMN] for r in pear] == ["hand"] * 12 + ["tool"] * 12
    assert {r[VIEW_SET_COLUMN] for r in views.to_pylist() if r["shape"] == "rake"} == {""}

    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["format_version"] == 2 and manifest["kind"] == "published"
    assert manifest["trials"] == 96
    assert manifest["source"]["trials"] == {"hand": 48, "tool": 48}
    assert len(manifest["config_hash"]) == 64
    assert any("different views" in n for n in summary.notes)


def test_identical_object_views_are_stored_once(tmp_path):
    src = write_synthetic_published(tmp_path / "src", reps=1, same_object_views=True)
    import_published(src, tmp_path / "run")
    views = read_views(tmp_path / "run" / "views" / "views.parquet")
    assert VIEW_SET_COLUMN not in views.column_names
    assert views.column("shape").to_pylist().count("pear") == 12


def test_missing_tool_files_import_the_hand_part(tmp_path):
    src = write_synthetic_published(tmp_path / "src", reps=1, tools=False)
    summary = import_published(src, tmp_path / "run")
    assert (summary.hand_trials, summary.tool_trials) == (24, 0)
    assert any("no tool files" in n and "hand part only" in n for n in summary.notes)
    assert read_trials(tmp_path / "run").num_rows == 24


def _break_line(path: Path, number: int, new: str) -> None:
    lines = path.read_text().splitlines()
    lines[number - 1] = new
    path.write_text("\n".join(lines) + "\n")


def test_malformed_descriptor_line_names_file_line_and_format(tmp_path):
    src = write_synthetic_published(tmp_path / "src", reps=1, tools=False)
    line = (src / "cont_desc_noheader.txt").read_text().splitlines()[6]
    _break_line(src / "cont_desc_noheader.txt", 7, " ".join(line.split()[:12]))  # a number lost
    with pytest.raises(DatasetError) as err:
        import_published(src, tmp_path / "run")
    assert str(err.value).startswith(
        "cont_desc_noheader.txt:7: expected 13 numbers `ID d1..d12`, got 12 fields")
    assert not (tmp_path / "run").exists()  # nothing written


@pytest.mark.parametrize(
    "file, line, text, message",
    [
        ("cont_desc_noheader.txt", 3, "1 0.8 0.4 0.5 0.3 0.6 0.2 0 0.05 0 x 0 0",
         "cont_desc_noheader.txt:3: expected 13 numbers `ID d1..d12`, got 'x' as d10"),
        ("cont_desc_noheader.txt", 2, "11 0.8 0.4 0.5 0.3 0.6 0.2 0 0.05 0 0 0 0",
         "cont_desc_noheader.txt:2: unknown shape ID 11; known IDs: 1 straight, 2 arched"),
        ("cont_eff_noheader.txt", 5, "1 4 draw -0.3 -0.1 0 0 -0.28",
         "cont_eff_noheader.txt:5: expected 11 fields `manipulatorID objectID actionName"),
        ("cont_eff_noheader.txt", 4, "1 4 pull -0.3 -0.1 0 0 -0.28 -0.1 0 0",
         "cont_eff_noheader.txt:4: unknown action 'pull'"),
        ("cont_eff_noheader.txt", 9, "4 1 draw -0.3 -0.1 0 0 -0.28 -0.1 0 0",
         "cont_eff_noheader.txt:9: manipulatorID 4 is not a hand posture or tool"),
        ("cont_eff_noheader.txt", 2, "1 6 draw -0.3 -0.1 0 0 -0.28 -0.1 0 0",
         "cont_eff_noheader.txt:2: wball (ID 6) has no views in cont_desc_noheader.txt"),
    ],
)
def test_malformed_lines_are_refused_with_file_and_line(tmp_path, file, line, text, message):
    src = write_synthetic_published(tmp_path / "src", reps=1, tools=False)
    _break_line(src / file, line, text)
    with pytest.raises(DatasetError, match=re.escape(message)):
        import_published(src, tmp_path / "run")


def test_out_holding_another_run_is_refused(imported, tmp_path):
    src, run, _ = imported
    import_published(src, run)  # the same files again: fine
    other = write_synthetic_published(tmp_path / "other", seed=5, reps=1)
    with pytest.raises(DatasetError, match="already holds an import of other files"):
        import_published(other, run)
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "notes.txt").write_text("mine")
    with pytest.raises(DatasetError, match="is not empty and holds no run manifest.json"):
        import_published(other, tmp_path / "busy")
    (tmp_path / "sim").mkdir()
    (tmp_path / "sim" / "manifest.json").write_text(json.dumps({"format_version": 1,
                                                                 "config_hash": "abc"}))
    with pytest.raises(DatasetError, match="already holds another run"):
        import_published(other, tmp_path / "sim")


def test_a_folder_without_published_files_is_refused(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetError, match="holds none of the published files"):
        import_published(tmp_path / "empty", tmp_path / "run")
    with pytest.raises(DatasetError, match="nowhere does not exist"):
        import_published(tmp_path / "nowhere", tmp_path / "run")


# --- export ---------------------------------------------------------------------------

NUMERIC_TRIAL_COLUMNS = ("init_x", "init_y", "final_x", "final_y", "dx", "dy")


def test_round_trip_import_export_import(imported, tmp_path):
    _, run, _ = imported
    summary = export_published(run, tmp_path / "pub")
    assert sorted(p.name for p in summary.files) == sorted(
        ["cont_desc_noheader.txt", "cont_eff_noheader.txt", "tool_cont_desc_noheader.txt",
         "tool_cont_eff_noheader.txt"])
    import_published(tmp_path / "pub", tmp_path / "again")
    a, b = read_trials(run), read_trials(tmp_path / "again")
    for c in (*NUMERIC_TRIAL_COLUMNS, "manipulator", "object", "action", "trial_id"):
        assert a.column(c).to_pylist() == b.column(c).to_pylist(), c
    va = read_views(run / "views" / "views.parquet")
    vb = read_views(tmp_path / "again" / "views" / "views.parquet")
    for c in (*DESCRIPTORS, "shape", "view", VIEW_SET_COLUMN):
        assert va.column(c).to_pylist() == vb.column(c).to_pylist(), c
    # u, v are unknown to a run: written as 0
    line = (tmp_path / "pub" / "cont_eff_noheader.txt").read_text().splitlines()[0].split()
    assert len(line) == 11 and line[5:7] == ["0", "0"] and line[9:11] == ["0", "0"]
    with pytest.raises(DatasetError, match="refusing to overwrite"):
        export_published(run, tmp_path / "pub")


def _simulated_run(run: Path) -> None:
    """A small run as a campaign writes it: our trial columns, all 13 descriptors."""
    rng = np.random.default_rng(3)
    rows = []
    for shape, n in (("straight", 3), ("rake", 2), ("pear", 2), ("ycup", 2)):
        for v in range(n):
            rows.append({"shape": shape, "view": v,
                         **{d: float(rng.uniform(0, 1)) for d in DESCRIPTORS}})
    write_views(views_table(rows), run / "views")
    trials = []
    for i, (m, o, status) in enumerate([("straight", "pear", "ok"), ("rake", "pear", "ok"),
                                        ("straight", "pear", "unsafe"), ("rake", "ycup", "ok")]):
        x0, y0, x1, y1 = -0.4, -0.1, -0.4 + 0.01 * i, -0.1 - 0.02 * i
        trials.append({"trial_id": f"t{i:03d}", "manipulator": m, "object": o, "action": "draw",
                       "repetition": 0, "seed": i, "status": status, "reason": "",
                       "init_x": x0, "init_y": y0, "final_x": x1, "final_y": y1,
                       "dx": x1 - x0, "dy": y1 - y0, "touched": True, "object_yaw": 0.0,
                       "friction": 0.5, "mass": 0.1, "sim_time": 3.0})
    write_part(trials_table(trials), run / "trials" / "part-0000.parquet")


def test_export_of_a_simulated_run(tmp_path):
    _simulated_run(tmp_path / "run")
    summary = export_published(tmp_path / "run", tmp_path / "pub")
    assert (summary.hand_trials, summary.tool_trials) == (1, 1)  # unsafe and ycup left out
    assert any("ycup" in n for n in summary.notes)
    desc = (tmp_path / "pub" / "cont_desc_noheader.txt").read_text().splitlines()
    assert [line.split()[0] for line in desc] == ["1", "1", "1", "4", "4"]
    assert all(len(line.split()) == 13 for line in desc)  # convexity_defects dropped
    tool_eff = (tmp_path / "pub" / "tool_cont_eff_noheader.txt").read_text().split()
    assert tool_eff[:3] == ["10", "4", "draw"]
    import_published(tmp_path / "pub", tmp_path / "back")
    back = read_trials(tmp_path / "back").to_pylist()
    assert [(r["manipulator"], r["dx"]) for r in back] == [("straight", 0.0),
                                                           ("rake", pytest.approx(0.01))]


# --- the affordance table -------------------------------------------------------------

def test_affordance_table_written_and_read_back(imported, tmp_path):
    _, run, _ = imported
    table = expand_affordances(read_trials(run), read_views(run / "views" / "views.parquet"))
    write_affordances(table, tmp_path, {"seed": 0})
    back, meta = read_affordances(tmp_path)
    assert back.equals(table) and meta == {"seed": "0"}
    assert [p.name for p in tmp_path.iterdir()] == ["affordances.parquet"]  # no temp file left
