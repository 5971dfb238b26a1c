"""The run directory: its layout, outputs refused before any work, no writing through links."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from icub_aff_sim.cli import main
from icub_aff_sim.storage.rundir import RunDir
from synthetic import write_synthetic_published


def test_outputs_that_are_files_are_refused_before_any_work(tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("x")
    cfg = Path(__file__).parents[2] / "experiments" / "smoke.toml"
    cases = [
        (["collect", "--config", str(cfg), "--out", str(afile), "--quiet"], "is a file"),
        (["reproduce", "--config", str(cfg), "--out", str(afile), "--quiet"], "is a file"),
        (["imagine", "pear", "--views", "1", "--out", str(afile), "--quiet"], "is a file"),
        (["collect", "--config", str(cfg), "--out", str(afile / "sub"), "--quiet"], "is a file"),
    ]
    for argv, message in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and message in err, (argv, err)
    assert afile.read_text() == "x"


def _literal_joins(path: Path) -> list[int]:
    """Lines of ``path`` that join a literal name onto a path (``x / "name"``, ``x / f"..."``)."""
    import ast

    out = []
    for n in ast.walk(ast.parse(path.read_text())):
        if isinstance(n, ast.BinOp) and isinstance(n.op, ast.Div) and (
                isinstance(n.right, ast.JoinedStr)
                or (isinstance(n.right, ast.Constant) and isinstance(n.right.value, str))):
            out.append(n.lineno)
    return out


def test_only_rundir_builds_paths_inside_a_run():
    """The run's layout has one owner: no other module joins a file name onto a path, but
    those that build the repository's assets/, read the installed icub-models and find the
    package's own experiment configs."""
    src = Path(__file__).parents[2] / "src" / "icub_aff_sim"
    joining = {p.relative_to(src).as_posix() for p in src.rglob("*.py") if _literal_joins(p)}
    assert joining == {"storage/rundir.py", "models/assets.py", "models/robot.py",
                       "sim/scene.py", "config/files.py"}, joining
    scene = (src / "sim" / "scene.py").read_text().splitlines()
    assert all("assets." in scene[i - 1] for i in _literal_joins(src / "sim" / "scene.py"))


def test_the_layout_and_its_views_and_tools_folders(tmp_path):
    from icub_aff_sim.storage.rundir import ViewsDir, as_run

    run = RunDir(tmp_path / "r")
    assert as_run(run) is run and as_run(str(run)).root == run.root
    assert run.views.table == tmp_path / "r" / "views" / "views.parquet"
    assert run.views.png("pear", 3) == tmp_path / "r" / "views" / "pear" / "003.png"
    assert run.tools.model("gen-001") == tmp_path / "r" / "assets" / "tools" / "gen-001.xml"
    assert run.transfer_report(RunDir(tmp_path / "real")).name == "transfer-real.json"
    assert run.clip("rake-pear-draw-000").parent == run.clips_dir == run.report_dir / "clips"
    # a folder imagine wrote, or a run holding one
    assert ViewsDir.of(run.root) == ViewsDir(run.root)  # no views yet: the folder itself
    run.views.root.mkdir(parents=True)
    run.views.table.write_bytes(b"")
    assert ViewsDir.of(run.root) == run.views
    assert Path(run) == run.root and str(run) == str(run.root)  # path-like in messages


def test_one_selector_of_ok_trials():
    import pyarrow as pa

    from icub_aff_sim.storage.schema import NOT_ATTEMPTED, TrialStatus, ok_trials

    t = pa.table({"status": ["ok", "unsafe", "unstable", "ok", "unreachable", "error"],
                  "trial_id": list("abcdef")})
    assert ok_trials(t).column("trial_id").to_pylist() == ["a", "d"]
    assert [s.value for s in NOT_ATTEMPTED] == ["unsafe", "unreachable"]
    assert {s.value for s in TrialStatus} == {"ok", "unsafe", "unreachable", "unstable", "error"}


@pytest.mark.parametrize("inside", ["report", "models", "trials/part-link.parquet", "views"])
def test_a_writer_never_writes_through_a_link_inside_the_run(tmp_path, capsys, inside):
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    (outside / "keep.txt").write_text("keep me\n")
    run = RunDir(tmp_path / "run")
    run.trials_dir.mkdir(parents=True)
    link = run.root / inside
    link.parent.mkdir(parents=True, exist_ok=True)
    link.symlink_to(outside / "keep.txt" if inside.endswith(".parquet") else outside)
    assert main(["evaluate", str(run.root)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and f"{link} is a symbolic link" in err, err
    assert sorted(p.name for p in outside.iterdir()) == ["keep.txt"]
    assert (outside / "keep.txt").read_text() == "keep me\n"


@pytest.mark.parametrize("argv, inside", [
    (["predict", "{run}", "--manipulator", "rake", "--object", "pear", "--action", "draw"],
     "models"),
    (["plot-effects", "{run}"], "report"),
])
def test_commands_that_cache_or_draw_into_a_run_never_write_through_a_link(
        tmp_path, capsys, argv, inside):
    run = tmp_path / "run"
    assert main(["import-published", str(write_synthetic_published(tmp_path / "pub", reps=1)),
                 "--out", str(run)]) == 0
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    shutil.rmtree(run / inside, ignore_errors=True)
    (run / inside).symlink_to(outside)
    capsys.readouterr()
    assert main([a.replace("{run}", str(run)) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and f"{run / inside} is a symbolic link" in err, err
    assert list(outside.iterdir()) == []
