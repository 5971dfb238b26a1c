"""The run directory: one manifest schema with its version checked, and the writer's lock."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from icub_aff_sim.cli import main
from icub_aff_sim.core.errors import DatasetError
from icub_aff_sim.storage.lock import RunLockedError
from icub_aff_sim.storage.manifest import FORMAT_VERSION, Manifest
from icub_aff_sim.storage.rundir import RunDir
from synthetic import write_synthetic_published

HOLD = """
import sys, time
from icub_aff_sim.storage.rundir import RunDir
with RunDir(sys.argv[1]).lock("holder"):
    print("held", flush=True)
    time.sleep(60)
"""


def _holder(run: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[2] / "src")}
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(run)], env=env, stdout=subprocess.PIPE,
                            text=True)
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_a_second_writer_is_refused_at_once_naming_the_holder(tmp_path):
    run = RunDir(tmp_path / "run")
    proc = _holder(run.root)
    try:
        start = time.perf_counter()
        with pytest.raises(RunLockedError) as err, run.lock("collect"):
            pass
        assert time.perf_counter() - start < 1.0
        assert f"pid {proc.pid} on {socket.gethostname()} (holder)" in str(err.value)
    finally:
        proc.kill()  # kill -9: the kernel drops its flock
        proc.wait()
    # the dead holder's lock is taken over, and reported as stale
    with run.lock("collect") as stale:
        assert stale is not None and f"pid {proc.pid}" in stale
        info = json.loads(run.lock_path.read_text())
        assert info["pid"] == os.getpid() and info["command"] == "collect"
        with run.lock("nested"):  # re-entrant within the process (reproduce -> collect)
            pass
    assert run.lock_path.read_text() == ""  # released cleanly
    with run.lock() as stale:
        assert stale is None


def test_every_writer_on_a_locked_run_exits_2_with_the_holder(tmp_path, capsys):
    cfg = Path(__file__).parents[2] / "experiments" / "smoke.toml"
    run = tmp_path / "run"
    proc = _holder(run)
    writers = [["collect", "--config", str(cfg), "--out", str(run), "--quiet"],
               ["reproduce", "--config", str(cfg), "--out", str(run), "--quiet"],
               ["import-published", str(write_synthetic_published(tmp_path / "pub", reps=1)),
                "--out", str(run)]]
    try:
        for argv in writers:
            assert main(argv) == 2, argv
            err = capsys.readouterr().err.strip()
            assert "\n" not in err and f"is being written by pid {proc.pid}" in err, err
        assert not (run / "trials").exists()  # nothing done
        (run / "trials").mkdir()
        assert main(["evaluate", str(run)]) == 2  # it writes models: a writer too
        assert f"is being written by pid {proc.pid}" in capsys.readouterr().err
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()


@pytest.mark.parametrize("kind", ["symlink", "hardlink", "folder", "loop"])
def test_a_lock_that_is_not_a_file_of_the_run_is_never_written_through(tmp_path, capsys, kind):
    outside = tmp_path / "precious.txt"
    outside.write_text("keep me\n")
    run = RunDir(tmp_path / "run")
    run.trials_dir.mkdir(parents=True)
    if kind == "symlink":
        run.lock_path.symlink_to(outside)
    elif kind == "hardlink":
        os.link(outside, run.lock_path)
    elif kind == "folder":
        run.lock_path.mkdir()
    else:
        run.lock_path.symlink_to(run.lock_path.name)  # a link to itself
    assert main(["evaluate", str(run.root)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and str(run.lock_path) in err and "run again" in err, err
    assert outside.read_text() == "keep me\n"  # untouched, not truncated


def test_deleting_the_lock_file_does_not_let_a_second_writer_in(tmp_path):
    run = RunDir(tmp_path / "run")
    proc = _holder(run.root)
    try:
        run.lock_path.unlink()  # the holder's lock file is gone ...
        with pytest.raises(RunLockedError), run.lock("collect"):  # ... its lock on the run is not
            pass
    finally:
        proc.kill()
        proc.wait()
    with run.lock("collect"):
        pass


@pytest.mark.parametrize(
    "text, message",
    [
        ("[1, 2]", "is not a run manifest (a JSON object); got a JSON list"),
        ('"hello"', "got a JSON str"),
        (json.dumps({"format_version": FORMAT_VERSION + 1, "kind": "campaign"}),
         f"manifest format version {FORMAT_VERSION + 1}; this icub-aff-sim"),
        (json.dumps({"format_version": "2", "kind": "campaign"}), "an unknown version"),
        (json.dumps({"kind": "campaign"}), "manifest format version None"),
        ("{not json", "is unreadable"),
    ],
)
def test_bad_manifests_are_refused_in_one_line(text, message, tmp_path, capsys):
    run = RunDir(tmp_path / "run")
    run.trials_dir.mkdir(parents=True)
    run.manifest_path.write_text(text)
    with pytest.raises(DatasetError, match=message.replace("(", r"\(").replace(")", r"\)")):
        run.manifest()
    assert main(["fidelity", str(run.root)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and ("manifest" in err or "unreadable" in err)


def test_version_1_manifests_of_both_old_schemas_are_read(tmp_path):
    old_campaign = {"format_version": 1, "package": "icub-aff-sim", "package_version": "0.1",
                    "config_hash": "abc", "experiment": "paper", "config": {"x": 1}, "trials": 480}
    old_import = {"format_version": 1, "config_hash": "f" * 64, "source": "published",
                  "source_dir": "/d", "files": {"a": "1"}, "trials": {"hand": 3, "tool": 4},
                  "views": {"pear": 2}}
    for raw, kind, trials in ((old_campaign, "campaign", 480), (old_import, "published", 7)):
        m = Manifest.from_json(raw, tmp_path / "manifest.json")
        assert (m.kind, m.trials, m.format_version) == (kind, trials, FORMAT_VERSION)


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
    those that build the repository's assets/ and read the installed icub-models."""
    src = Path(__file__).parents[2] / "src" / "icub_aff_sim"
    joining = {p.relative_to(src).as_posix() for p in src.rglob("*.py") if _literal_joins(p)}
    assert joining == {"storage/rundir.py", "models/assets.py", "models/robot.py",
                       "sim/scene.py"}, joining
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


def test_where_a_folder_cannot_be_locked_a_removed_lock_file_stops_the_writer(tmp_path,
                                                                               monkeypatch):
    import errno
    import fcntl

    from icub_aff_sim.storage import lock

    real = fcntl.flock

    def no_folder_locks(fd, op):  # as some network file systems answer for a folder
        if os.path.isdir(f"/proc/self/fd/{fd}"):
            raise OSError(errno.ENOLCK, "No locks available")
        return real(fd, op)

    monkeypatch.setattr(lock.fcntl, "flock", no_folder_locks)
    run = RunDir(tmp_path / "run")
    with run.lock("collect"):
        run.check_lock()  # its own lock file: fine
        run.lock_path.unlink()
        with pytest.raises(DatasetError, match="was removed or replaced while this process held"):
            run.check_lock()
