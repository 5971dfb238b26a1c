"""The writer's lock: a second writer refused at once naming the holder, a dead holder's
lock taken over, a lock file that is not the run's own never written through."""

from __future__ import annotations

import json
import os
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
