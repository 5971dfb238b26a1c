"""Clean exits: one-line errors before any work, honest rows, quiet interruptions."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from icub_aff_sim.cli import main
from icub_aff_sim.config import NoiseConfig
from icub_aff_sim.sim.spec import TrialSpec
from icub_aff_sim.sim.trial import TrialRunner
from icub_aff_sim.storage.rundir import RunDir

ROOT = Path(__file__).parents[2]
SMOKE = ROOT / "experiments" / "smoke.toml"


def _one_line(capsys, message: str) -> None:
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and message in err, err


def test_config_errors_are_one_line_before_any_work(tmp_path, capsys):
    latin = tmp_path / "latin1.toml"
    latin.write_bytes(SMOKE.read_bytes().replace(b'name = "smoke"', b'name = "caf\xe9"'))
    zero = tmp_path / "zero.toml"
    zero.write_text(SMOKE.read_text().replace("views = 3", 'views = 3\nsize = "0x0"'))
    for cfg, message in ((latin, "is not UTF-8 text"), (zero, "size must be within 16..4096"),
                         (tmp_path, "Is a directory")):
        for command in ("collect", "reproduce"):
            out = tmp_path / f"run-{command}"
            assert main([command, "--config", str(cfg), "--out", str(out), "--quiet"]) == 2
            _one_line(capsys, message)
            assert not out.exists()


def test_output_paths_are_checked_before_any_work(tmp_path, capsys):
    run = RunDir(tmp_path / "run")
    run.trials_dir.mkdir(parents=True)
    (tmp_path / "adir").mkdir()
    cases = [
        (["plot-effects", str(run.root), "--out", str(tmp_path / "adir")], "is a directory"),
        (["regress", str(run.root), "--golden", str(tmp_path / "adir"), "--update"], "is a directory"),
        (["export-published", str(run.root), "--out", str(SMOKE)], "is a file"),
        (["imagine", "pear", "--out", "/proc/icub-aff-sim", "--quiet"], "cannot be created in /proc"),
    ]
    for argv, message in cases:
        assert main(argv) == 2, argv
        _one_line(capsys, message)


def test_describe_reports_each_bad_image_by_name_and_goes_on(tmp_path, capsys):
    white, disc = tmp_path / "white.png", tmp_path / "disc.png"
    cv2.imwrite(str(white), np.full((30, 40), 255, np.uint8))
    mask = np.zeros((60, 60), np.uint8)
    cv2.circle(mask, (30, 30), 15, 255, -1)
    cv2.imwrite(str(disc), mask)
    assert main(["describe", str(white)]) == 2  # not the image frame as a shape
    _one_line(capsys, "reaches all four borders")
    assert main(["describe", str(tmp_path)]) == 2
    _one_line(capsys, "is a directory")
    assert main(["describe", str(white), str(disc), str(tmp_path / "nothere.png")]) == 3
    captured = capsys.readouterr()
    errors = captured.err.strip().splitlines()
    assert len(errors) == 2 and "white.png" in errors[0] and "nothere.png: no such file" in errors[1]
    rows = captured.out.strip().splitlines()
    assert len(rows) == 2 and rows[1].startswith(f"{disc},0.94")  # the good one is described


def test_trials_that_never_acted_have_no_effect_not_a_zero_one():
    runner = TrialRunner(NoiseConfig(hand_region=(-0.10, -0.09, -0.2, -0.19), yaw=False))
    result = runner.run(TrialSpec("straight-pear-push-000", "straight", "pear", "push", 0, 1))
    assert result.status == "unsafe"
    row = result.row()
    assert math.isfinite(row["init_x"]) and math.isnan(row["final_x"])
    assert math.isnan(row["dx"]) and math.isnan(row["dy"])


INTERRUPT_CONFIG = """
[experiment]
name = "interrupt"
seed = 5
[campaign]
manipulators = ["straight", "rake"]
objects = ["pear", "ylego"]
actions = ["tapFromLeft", "tapFromRight", "draw", "push"]
repetitions = 12
"""
INTERRUPT_TRIALS = 2 * 2 * 4 * 12  # 192: a minute or more at 2 workers


@pytest.mark.slow
@pytest.mark.parametrize("sig, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_interrupted_collect_saves_what_it_has_and_says_how_to_resume(sig, status, tmp_path):
    """Ctrl-C (SIGINT to the whole process group, as a terminal sends it) and SIGTERM:
    no tracebacks, one line, every finished trial written, and the rerun completes."""
    cfg = tmp_path / "c.toml"
    cfg.write_text(INTERRUPT_CONFIG)
    run = tmp_path / "run"
    cmd = [sys.executable, "-m", "icub_aff_sim.cli", "collect", "--config", str(cfg), "--out",
           str(run), "--workers", "2", "--quiet"]
    env = dict(os.environ, ICUB_AFF_SIM_FLUSH_EVERY="1000")  # everything still buffered

    def own_group():
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        os.setsid()

    proc = subprocess.Popen(cmd, env=env, preexec_fn=own_group, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    # the driver runs trials from its first second (the spawned worker joins ~2 s later):
    # after 8 s some trials are done and, at the 5-10 trials/s of 2 workers on 2 cores,
    # most of the 192 are not (at 25 s a faster VM finishes them all)
    time.sleep(8)
    os.killpg(proc.pid, sig)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == status
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    done = RunDir(run).trials().num_rows
    n = INTERRUPT_TRIALS
    assert 0 < done < n and f"{done} of {n} trials" in lines[0]
    assert f"{n - done} remaining; run the same command again to resume" in lines[0]
    assert subprocess.run(cmd, env=env, capture_output=True).returncode == 0
    ids = RunDir(run).trials().column("trial_id").to_pylist()
    assert len(ids) == len(set(ids)) == INTERRUPT_TRIALS


def test_mujoco_warnings_go_into_the_reason_not_onto_the_terminal(capfd):
    import mujoco

    from icub_aff_sim.sim.spec import TrialResult

    runner = TrialRunner()
    scene = runner.scene("straight", "pear")[0]

    def diverging(spec, observer=None):  # a trial whose physics blows up (NaN in the state)
        scene.data.qpos[0] = np.nan
        mujoco.mj_step(scene.model, scene.data)
        return TrialResult(spec, "ok", init=(-0.35, -0.2), final=(-0.35, -0.2))

    runner._run = diverging
    result = runner.run(TrialSpec("straight-pear-push-000", "straight", "pear", "push", 0, 1))
    assert result.status == "unstable"
    assert result.reason.startswith("MuJoCo: Nan, Inf or huge value in QPOS"), result.reason
    assert math.isnan(result.row()["dx"])
    out, err = capfd.readouterr()
    assert "QPOS" not in out + err
    # the callback is restored: other code sees MuJoCo's warnings as before
    assert mujoco.get_mju_user_warning() is not None


def test_a_reader_that_stops_early_ends_the_command_quietly():
    """`icub-aff-sim ... | head`: when stdout's reader is gone the command stops without an
    error line or a traceback, with a shell's status for a closed pipe (141)."""
    proc = subprocess.Popen([sys.executable, "-m", "icub_aff_sim.cli", "numerics"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 141
    assert err == ""
