"""Bad arguments and damaged runs: one line on stderr that says what to fix, exit 2, and
nothing created by a check that comes before the work (no run folder, no .lock)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from icub_aff_sim.cli import main
from icub_aff_sim.storage.published import import_published
from synthetic import write_synthetic_published

SMOKE = Path(__file__).parents[2] / "experiments" / "smoke.toml"


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory) -> Path:
    """The smoke campaign (8 trials), collected once for the module."""
    out = tmp_path_factory.mktemp("smoke") / "run"
    assert main(["collect", "--config", str(SMOKE), "--out", str(out), "--workers", "1",
                 "--quiet"]) == 0
    return out


@pytest.fixture(scope="module")
def imported_run(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("imported")
    import_published(write_synthetic_published(root / "src", reps=1), root / "run")
    return root / "run"


@pytest.fixture
def places(smoke_run, imported_run, tmp_path, monkeypatch) -> dict[str, Path]:
    """Paths the cases name: a copy of the smoke run without its .lock (so a lock taken
    shows), an imported run, a plain file, paths that do not exist, and an empty
    working folder (where an empty path would write)."""
    run = tmp_path / "run"
    shutil.copytree(smoke_run, run)
    (run / ".lock").unlink(missing_ok=True)
    (tmp_path / "file.txt").write_text("not a run\n")
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    return {"run": run, "imported": imported_run, "file": tmp_path / "file.txt",
            "new": tmp_path / "new", "missing": tmp_path / "missing", "cwd": cwd,
            "smoke": SMOKE}


def _tree(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*")) if root.exists() else []


def _refused(argv: list[str], places: dict[str, Path], capsys) -> tuple[str, str]:
    """Run the command, assert exit 2 and one stderr line; that line and stdout."""
    argv = [a.format(**places) for a in argv]
    assert main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"icub-aff-sim {argv[0]}: error: "), lines[0]
    return lines[0], captured.out


COLLECT = ["collect", "--config", "{smoke}", "--workers", "1", "--quiet"]
REPRODUCE = ["reproduce", "--config", "{smoke}", "--workers", "1", "--quiet"]
IMAGINE = ["imagine", "pear", "--views", "1", "--quiet"]

BEFORE_WORK = {
    # an empty path is the current folder: refused, for every path of every command
    "collect --out ''": (COLLECT + ["--out", ""], ["--out is empty"]),
    "collect --config ' '": (["collect", "--config", " ", "--out", "{new}"], ["--config is empty"]),
    "reproduce --out ''": (REPRODUCE + ["--out", ""], ["--out is empty"]),
    "reproduce --real ''": (REPRODUCE + ["--out", "{new}", "--real", ""], ["--real is empty"]),
    "imagine --out ''": (IMAGINE + ["--out", ""], ["--out is empty"]),
    "imagine --run ''": (IMAGINE + ["--out", "{new}", "--run", ""], ["--run is empty"]),
    "evaluate ''": (["evaluate", ""], ["RUN is empty"]),
    "replay --out ''": (["replay", "{run}", "x", "--out", ""], ["--out is empty"]),
    "transfer --test ''": (["transfer", "--train", "{run}", "--test", ""], ["--test is empty"]),
    "regress --golden ''": (["regress", "{run}", "--golden", "", "--update"],
                            ["--golden is empty"]),
    "fidelity --views ''": (["fidelity", "--views", "\t"], ["--views is empty"]),
    "describe ''": (["describe", ""], ["IMAGE is empty"]),
    "import-published --out ''": (["import-published", "{imported}", "--out", ""],
                                  ["--out is empty"]),
    "export-published --out ''": (["export-published", "{run}", "--out", ""], ["--out is empty"]),
    "plot-effects --out ''": (["plot-effects", "{run}", "--out", " "], ["--out is empty"]),
    # imagine --run is never ignored
    "imagine --run missing": (IMAGINE + ["--out", "{new}", "--run", "{missing}"],
                              ["--run", "missing does not exist", "give a run directory"]),
    "imagine --run file": (IMAGINE + ["--out", "{new}", "--run", "{file}"],
                           ["--run", "is a file, not a run directory"]),
    "imagine --run without tools": (IMAGINE + ["--out", "{new}", "--run", "{run}"],
                                    ["has no generated tools", "leave --run out"]),
    # counts checked before the run's folder and lock
    "collect --workers 0": (COLLECT[:3] + ["--out", "{new}", "--workers", "0"],
                            ["--workers must be at least 1, got 0"]),
    "collect --limit -1": (COLLECT + ["--out", "{new}", "--limit", "-1"],
                           ["--limit must be 0 or more, got -1"]),
    "collect --workers 0 into a run": (COLLECT[:3] + ["--out", "{run}", "--workers", "0"],
                                       ["--workers must be at least 1"]),
    "reproduce --workers 0": (REPRODUCE[:3] + ["--out", "{new}", "--workers", "0"],
                              ["--workers must be at least 1"]),
    "regress --update --workers 0": (["regress", "{run}", "--golden", "{new}/golden.json",
                                      "--update", "--workers", "0"],
                                     ["--workers must be at least 1"]),
    "evaluate --train-fraction 2": (["evaluate", "{run}", "--train-fraction", "2"],
                                    ["--train-fraction", "got 2.0"]),
    # argument combinations and inputs checked before anything is printed
    "fidelity --real-views without --views": (["fidelity", "{run}", "--real-views", "{run}"],
                                              ["--real-views", "give --views too"]),
    "fidelity --views file": (["fidelity", "{run}", "--views", "{file}"],
                              ["--views", "is a file, not a run or views directory"]),
    "fidelity --real-views missing": (["fidelity", "{run}", "--views", "{imported}", "--real-views",
                                       "{missing}"], ["--real-views", "does not exist"]),
    # replay: the trial and the run, before the video it names
    "replay empty trial id": (["replay", "{run}", ""],
                              ["the trial id is empty", "of the 8 trial ids", "trial_id column"]),
    "replay unknown trial id": (["replay", "{run}", "zzz"],
                                ["has no trial 'zzz'", "such as", "trial_id column"]),
    "replay imported run": (["replay", "{imported}", "straight-pear-draw-000"],
                            ["is an imported run", "no simulation to replay"]),
    # a file is not a run, and is not said to be missing
    "select file": (["select", "{file}", "--action", "draw"], ["file.txt is a file, not a run"]),
    "transfer --train file": (["transfer", "--train", "{file}", "--test", "{run}"],
                              ["--train", "is a file, not a run directory"]),
    "transfer --test file": (["transfer", "--train", "{run}", "--test", "{file}"],
                             ["--test", "is a file, not a run directory"]),
    "predict file": (["predict", "{file}", "--manipulator", "rake", "--object", "pear",
                      "--action", "draw"], ["is a file, not a run directory"]),
    "evaluate file": (["evaluate", "{file}"], ["is a file, not a run directory"]),
    "regress file": (["regress", "{file}", "--golden", "{new}/g.json"],
                     ["is a file, not a run directory"]),
    "replay file": (["replay", "{file}", "x"], ["is a file, not a run directory"]),
    "export-published file": (["export-published", "{file}"], ["is a file, not a run directory"]),
    "plot-effects file": (["plot-effects", "{file}"], ["is a file, not a run directory"]),
    "fidelity file": (["fidelity", "{file}"], ["is a file, not a run directory"]),
    "import-published file": (["import-published", "{file}", "--out", "{new}"],
                              ["is a file, not a folder"]),
    "reproduce --real file": (REPRODUCE + ["--out", "{new}", "--real", "{file}"],
                              ["--real", "is a file"]),
    "evaluate missing": (["evaluate", "{missing}"], ["does not exist", "give a run directory"]),
}


@pytest.mark.parametrize("argv, words", BEFORE_WORK.values(), ids=BEFORE_WORK.keys())
def test_refused_in_one_line_before_anything_is_created(argv, words, places, capsys):
    trees = {k: _tree(places[k]) for k in ("run", "imported", "cwd")}
    line, out = _refused(argv, places, capsys)
    assert all(w in line for w in words), line
    assert out == ""  # nothing printed before the refusal
    assert not places["new"].exists() and not places["missing"].exists()
    assert {k: _tree(places[k]) for k in trees} == trees  # no .lock, no run folder, no file


def test_a_damaged_trials_part_says_which_file_and_what_to_do(places, capsys):
    run = places["run"]
    part = next((run / "trials").glob("part-*.parquet"))
    data = part.read_bytes()
    part.write_bytes(data[: len(data) // 2])  # cut short, as a crash in a copy would
    for argv in (COLLECT + ["--out", str(run)], ["evaluate", str(run)]):
        line, _ = _refused(argv, places, capsys)
        assert f"{part} is damaged" in line and "Parquet magic bytes not found" in line, line
        assert f"move it out of {run / 'trials'}" in line and "will be run again" in line, line
    # the advice works: the part moved away, collecting resumes and runs its trials again
    part.rename(places["cwd"] / part.name)
    argv = [a.format(**places) for a in COLLECT + ["--out", str(run), "--limit", "2"]]
    assert main(argv) == 0
    assert "2 trials run" in capsys.readouterr().out


def test_describe_says_the_shape_vanished_under_the_median_filter(tmp_path, capsys):
    line = np.zeros((60, 60), np.uint8)
    line[10:50, 30:32] = 255  # 2 px wide: a 5 px median filter erases it
    Image.fromarray(line).save(tmp_path / "thin.png")
    assert main(["describe", str(tmp_path / "thin.png"), "--smooth", "3"]) == 0
    capsys.readouterr()
    assert main(["describe", str(tmp_path / "thin.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "the shape vanished under --smooth 5" in err[0], err
    assert "give a smaller --smooth, such as 3, or 0 (off)" in err[0], err


@pytest.mark.parametrize("command", ["imagine", "describe", "collect", "plot-effects", "fidelity",
                                     "reproduce", "import-published", "export-published",
                                     "evaluate", "predict", "select", "regress", "transfer",
                                     "replay", "view", "numerics"])
def test_an_argument_error_is_one_line_naming_the_help(command, capsys):
    with pytest.raises(SystemExit) as stop:
        main([command, "--no-such-option"])
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err, err
    assert err.startswith(f"icub-aff-sim {command}: error: ")
    assert err.endswith(f"(see icub-aff-sim {command} --help)")
