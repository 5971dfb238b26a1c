"""What the system refuses (a full disk, a read-only run, a folder where a file belongs, a
symbolic link loop) is one line and exit status 2, found before the work where it can
be; a full disk loses no finished trial that fits."""

import errno
import json
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from configs import campaign_toml
from icub_aff_sim import cli
from icub_aff_sim.cli import main
from icub_aff_sim.core.errors import WriteError
from icub_aff_sim.core.io import atomic_write_bytes, atomic_write_json, describe_os_error
from icub_aff_sim.pipeline import campaign
from icub_aff_sim.storage import rundir
from icub_aff_sim.storage.tables import read_trials
from synthetic import write_synthetic_published

TINY = campaign_toml("tiny", 3, ["straight", "rake"], ["ylego"], ["tapFromLeft", "draw"])
FULL = OSError(errno.ENOSPC, "No space left on device")


def one_error_line(capsys, command: str) -> str:
    err = capsys.readouterr().err
    lines = [line for line in err.strip().splitlines()  # beyond x86-64, a note on numerics
             if not line.startswith(f"icub-aff-sim {command}: numerics:")]
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith(f"icub-aff-sim {command}: error: "), err
    return lines[0]


def refuse_work(monkeypatch, module, name: str) -> None:
    """Make ``module.name`` (the work a check must come before) fail the test if called."""
    def called(*args, **kwargs):
        raise AssertionError(f"{name} ran before the refusal")

    monkeypatch.setattr(module, name, called)


@pytest.fixture
def tiny_cfg(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return path


def full_disk_after(monkeypatch, parts: int, rows_that_fit: int | None = None) -> list[int]:
    """Trials parts are refused with ENOSPC once ``parts`` were written, or (with
    ``rows_that_fit``) when one holds more rows; the rows of each part written."""
    write_table = pq.write_table
    written: list[int] = []

    def write(table, where, *args, **kwargs):
        if ".part-" in Path(where).name:
            if len(written) >= parts or (rows_that_fit and table.num_rows > rows_that_fit):
                raise FULL
            written.append(table.num_rows)
        return write_table(table, where, *args, **kwargs)

    monkeypatch.setattr(pq, "write_table", write)
    return written


# --- a full disk during a campaign -----------------------------------------------------

def test_full_disk_during_collect_keeps_what_was_written_and_resumes(tiny_cfg, tmp_path,
                                                                     monkeypatch, capsys):
    monkeypatch.setattr(campaign, "FLUSH_EVERY", 1)
    written = full_disk_after(monkeypatch, parts=2)
    run = tmp_path / "run"
    argv = ["collect", "--config", str(tiny_cfg), "--out", str(run), "--workers", "1", "--quiet"]
    assert main(argv) == 2
    line = one_error_line(capsys, "collect")
    assert written == [1, 1]
    assert "the disk is full" in line and str(run / "trials") in line
    assert "2 of 4 trials are saved" in line and "1 finished trial could not be written" in line
    assert line.endswith("free some space, then run the same command again to resume")
    assert read_trials(run).num_rows == 2
    assert not list((run / "trials").glob(".*"))  # no temporary file left behind

    monkeypatch.undo()
    assert main(argv) == 0
    ids = read_trials(run).column("trial_id").to_pylist()
    assert len(ids) == len(set(ids)) == 4
    assert "2 trials run" in capsys.readouterr().out


def test_full_disk_writes_the_trials_that_still_fit(tiny_cfg, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(campaign, "FLUSH_EVERY", 2)
    written = full_disk_after(monkeypatch, parts=99, rows_that_fit=1)  # room for small parts
    run = tmp_path / "run"
    assert main(["collect", "--config", str(tiny_cfg), "--out", str(run), "--workers", "1",
                 "--quiet"]) == 2
    line = one_error_line(capsys, "collect")
    assert written == [1, 1]  # the part of two refused, then each trial on its own
    assert "2 of 4 trials are saved" in line and "could not be written" not in line
    assert read_trials(run).num_rows == 2


def test_full_disk_during_reproduce_says_what_is_saved(tiny_cfg, tmp_path, monkeypatch, capsys):
    from icub_aff_sim.pipeline import reproduce

    monkeypatch.setattr(reproduce, "_imagination", lambda *a: "not rendered here")
    monkeypatch.setattr(campaign, "FLUSH_EVERY", 1)
    full_disk_after(monkeypatch, parts=1)
    run = tmp_path / "run"
    assert main(["reproduce", "--config", str(tiny_cfg), "--out", str(run), "--workers", "1",
                 "--quiet"]) == 2
    line = one_error_line(capsys, "reproduce")
    assert "1 of 4 trials are saved" in line and line.endswith("to resume")
    assert read_trials(run).num_rows == 1


@pytest.mark.parametrize("code, reason", [
    (errno.ENOSPC, "the disk is full"),
    (errno.EDQUOT, "the disk quota is exceeded"),
    (errno.EROFS, "the file system is read-only"),
    (errno.EACCES, "permission denied"),
])
def test_a_refused_manifest_is_one_line(code, reason, tiny_cfg, tmp_path, monkeypatch, capsys):
    real = Path.write_bytes

    def write_bytes(self, data):
        if self.name.startswith(".manifest.json."):
            raise OSError(code, "refused")
        return real(self, data)

    monkeypatch.setattr(Path, "write_bytes", write_bytes)
    run = tmp_path / "run"
    assert main(["collect", "--config", str(tiny_cfg), "--out", str(run), "--quiet"]) == 2
    line = one_error_line(capsys, "collect")
    assert f"cannot write {run / 'manifest.json'}: {reason};" in line
    assert not (run / "manifest.json").exists() and not list(run.glob(".manifest*"))
    monkeypatch.undo()  # the next run is not refused for what the failed one left
    assert main(["collect", "--config", str(tiny_cfg), "--out", str(run), "--quiet",
                 "--limit", "0"]) == 0


# --- the writers' one line --------------------------------------------------------------

@pytest.mark.parametrize("in_the_way, reason", [
    ("a/b/c.json", "a folder is in the way"),
    ("a", "a part of its path is a file, not a folder ({tmp}/a)"),
    ("loop", "a symbolic link loop in its path ({tmp}/a)"),
])
def test_a_path_in_the_way_is_named(in_the_way, reason, tmp_path):
    target = tmp_path / "a" / "b" / "c.json"
    if in_the_way == "loop":
        (tmp_path / "a").symlink_to("a")
    elif in_the_way == "a":
        (tmp_path / "a").write_text("x")
    else:
        target.mkdir(parents=True)
    with pytest.raises(WriteError) as caught:
        atomic_write_json(target, {"x": 1})
    assert str(caught.value).startswith(f"cannot write {target}: {reason.format(tmp=tmp_path)}")


def test_a_read_only_folder_is_named(tmp_path, monkeypatch):
    import tempfile

    def mkstemp(*args, **kwargs):
        raise OSError(errno.EROFS, "Read-only file system", str(tmp_path / ".x.abc"))

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    with pytest.raises(WriteError) as caught:
        atomic_write_bytes(tmp_path / "x", b"1")
    assert str(caught.value) == (f"cannot write {tmp_path / 'x'}: the file system is read-only; "
                                 "choose a writable place")
    assert caught.value.errno == errno.EROFS and not caught.value.disk_full


def test_an_unexpected_os_error_is_one_line(monkeypatch, capsys):
    def refused(args):
        """Refused.

        example: none
        """
        raise PermissionError(errno.EACCES, "Permission denied", "/srv/runs/x")

    monkeypatch.setattr("icub_aff_sim.cli.system._cmd_numerics", refused)
    assert main(["numerics"]) == 2
    assert one_error_line(capsys, "numerics") == (
        "icub-aff-sim numerics: error: /srv/runs/x: permission denied; make it writable for "
        "this user or choose another place")
    assert describe_os_error(OSError(errno.ELOOP, "x", "/r/v")).startswith(
        "/r/v: a symbolic link loop in its path")


# --- checked before the work --------------------------------------------------------------

@pytest.fixture
def manifest_run(tmp_path):
    """A folder that looks like a campaign run (its config and trials are never reached)."""
    from icub_aff_sim.storage.manifest import Manifest

    run = tmp_path / "run"
    (run / "trials").mkdir(parents=True)
    manifest = Manifest(kind="campaign", experiment="x", config_hash="0" * 16, trials=1)
    (run / "manifest.json").write_text(json.dumps(manifest.as_json()))
    return run


@pytest.mark.parametrize("out, message", [
    ("/proc/x.mp4", "its folder /proc is not writable"),
    ("{tmp}/folder.gif", "is a directory, not a file"),
    ("{tmp}/file/x.gif", "its folder {tmp}/file is a file, not a directory"),
    ("{tmp}/loop/x.mp4", "{tmp}/loop is a symbolic link that leads nowhere"),
])
def test_replay_refuses_an_unwritable_out_before_rendering(out, message, manifest_run, tmp_path,
                                                           monkeypatch, capsys):
    from icub_aff_sim.pipeline import replay

    (tmp_path / "folder.gif").mkdir()
    (tmp_path / "file").write_text("x")
    (tmp_path / "loop").symlink_to("loop")
    refuse_work(monkeypatch, replay, "replay_trial")
    # the run and its trial pass their own checks here: this is about --out alone
    monkeypatch.setattr(replay, "run_config", lambda run: None)
    monkeypatch.setattr(replay, "stored_trial", lambda run, trial_id: None)
    out = out.format(tmp=tmp_path)
    assert main(["replay", str(manifest_run), "rake-ylego-draw-000", "--out", out]) == 2
    line = one_error_line(capsys, "replay")
    assert f"--out {out}" in line and message.format(tmp=tmp_path) in line


def test_replay_reads_the_manifest_like_every_command(manifest_run, capsys):
    (manifest_run / "manifest.json").write_text("[1, 2]")
    assert main(["replay", str(manifest_run), "rake-ylego-draw-000", "--out",
                 str(manifest_run / "x.gif")]) == 2
    assert "is not a run manifest (a JSON object); got a JSON list" in one_error_line(capsys,
                                                                                      "replay")


@pytest.mark.parametrize("argv", [
    ["replay", "RUN", "rake-ylego-draw-000", "--out", "x.gif"],
    ["view", "--manipulator", "rake"],
    ["imagine", "pear", "--views", "1", "--out", "OUT"],
    ["collect", "--config", "experiments/smoke.toml", "--out", "OUT"],
])
@pytest.mark.parametrize("value", ["foo", "EGL", "glx"])
def test_an_unknown_mujoco_gl_is_one_line(argv, value, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("MUJOCO_GL", value)
    argv = [str(tmp_path / a) if a in ("RUN", "OUT") else a for a in argv]
    assert main(argv) == 2
    line = one_error_line(capsys, argv[0])
    assert f"MUJOCO_GL={value!r} is not a rendering backend: set it to egl" in line
    assert "glfw" in line and "osmesa" in line
    assert not (tmp_path / "OUT").exists()


def test_the_accepted_mujoco_gl_values_pass(monkeypatch):
    for value in ("egl", "glfw", "osmesa", "", "off"):
        monkeypatch.setenv("MUJOCO_GL", value)
        cli._check_mujoco_gl()


@pytest.mark.parametrize("damage, message", [
    ("read-only", "--train {run}/report/transfer-test.json: its folder {run}/report is not "
                  "writable: Read-only file system"),
    ("report is a file", "--train {run}/report/transfer-test.json: its folder {run}/report "
                         "is a file, not a directory"),
    ("models is a file", "--train {run}/models is a file, not a directory"),
])
def test_transfer_refuses_a_train_run_it_cannot_write_before_training(damage, message, tmp_path,
                                                                      monkeypatch, capsys):
    from icub_aff_sim.learning import transfer as learning

    run = tmp_path / "train"
    (run / "trials").mkdir(parents=True)
    if damage == "read-only":  # root ignores permission bits: the file system refuses
        (run / "report").mkdir()

        def read_only(*args, **kwargs):
            raise OSError(errno.EROFS, "Read-only file system")

        monkeypatch.setattr(rundir.tempfile, "TemporaryFile", read_only)
    else:
        (run / damage.split()[0]).write_text("x")
    refuse_work(monkeypatch, learning, "transfer_runs")
    (tmp_path / "test" / "trials").mkdir(parents=True)
    assert main(["transfer", "--train", str(run), "--test", str(tmp_path / "test")]) == 2
    assert message.format(run=run) in one_error_line(capsys, "transfer")


@pytest.mark.parametrize("loop", ["views", "views/pear"])
def test_imagine_refuses_a_symlink_loop_in_views_before_rendering(loop, tmp_path, monkeypatch,
                                                                  capsys):
    from icub_aff_sim.pipeline import imagine

    run = tmp_path / "run"
    run.mkdir()
    if loop != "views":
        (run / "views").mkdir()
    (run / loop).symlink_to(Path(loop).name)
    refuse_work(monkeypatch, imagine, "imagine")
    assert main(["imagine", "pear", "--views", "1", "--out", str(run / "views")]) == 2
    line = one_error_line(capsys, "imagine")
    assert f"{run / loop} is a symbolic link that leads nowhere (a loop" in line


@pytest.mark.parametrize("argv", [
    ["predict", "{run}", "--manipulator", "rake", "--object", "pear", "--action", "draw"],
    ["select", "{run}", "--action", "draw"],
])
def test_queries_answer_on_a_read_only_run_without_keeping_caches(argv, tmp_path, monkeypatch,
                                                                   capsys):
    run = tmp_path / "run"
    assert main(["import-published", str(write_synthetic_published(tmp_path / "pub", reps=1)),
                 "--out", str(run)]) == 0
    before = sorted(p.relative_to(run) for p in run.rglob("*"))

    def read_only(*args, **kwargs):  # root ignores permission bits: the file system refuses
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(rundir.tempfile, "TemporaryFile", read_only)
    capsys.readouterr()
    assert main([a.replace("{run}", str(run)) for a in argv]) == 0
    assert capsys.readouterr().out.strip()  # it answered
    assert sorted(p.relative_to(run) for p in run.rglob("*")) == before  # and kept nothing
