"""Looking at trials: replay to video (the same final position as stored), recorded
trajectories, the viewer, and progress lines a log can hold."""

import io
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest

from icub_aff_sim.cli import main
from icub_aff_sim.config import load_config, parse_config
from icub_aff_sim.core.progress import Progress
from icub_aff_sim.pipeline.campaign import run_campaign
from icub_aff_sim.pipeline.film import read_video
from icub_aff_sim.sim.trajectory_table import read_trajectories, recorded_trial_ids
from icub_aff_sim.storage.schema import NOT_ATTEMPTED
from icub_aff_sim.storage.tables import read_trials

ROOT = Path(__file__).parents[2]
SMOKE = ROOT / "experiments" / "smoke.toml"


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """The smoke campaign collected with --record (1 worker)."""
    out = tmp_path_factory.mktemp("recorded")
    assert main(["collect", "--config", str(SMOKE), "--out", str(out), "--workers", "1",
                 "--record", "--quiet"]) == 0
    return out


def test_recording_changes_no_trial(recorded, tmp_path):
    plain = tmp_path / "plain"
    run_campaign(load_config(SMOKE), plain, workers=1, progress=False, limit=4)
    ids = read_trials(plain).column("trial_id").to_pylist()
    with_observer = read_trials(recorded)
    with_observer = with_observer.filter(pc.is_in(with_observer["trial_id"], pa.array(ids)))
    # to_pandas: a trial that did not act has NaN final positions, equal to themselves here
    assert len(ids) == 4 and with_observer.to_pandas().equals(read_trials(plain).to_pandas())
    assert not (plain / "trajectories").exists()


def test_one_trajectory_per_trial_ending_at_the_final_position(recorded):
    trials = read_trials(recorded).to_pylist()
    traj = read_trajectories(recorded)
    # with the robot's noise one smoke trial's plan is out of reach: it never acted, so it
    # has no trajectory (NOT_ATTEMPTED); every trial that acted has one
    acted = [r for r in trials if r["status"] not in NOT_ATTEMPTED]
    assert len(trials) == 8 and {r["status"] for r in acted} == {"ok"} and len(acted) >= 7
    assert set(traj.column("trial_id").to_pylist()) == {r["trial_id"] for r in acted}
    for r in acted:
        t = traj.filter(pc.equal(traj["trial_id"], r["trial_id"])).to_pylist()
        # 25 Hz from the first control period to the end of the trial
        assert [s["step"] for s in t] == list(range(len(t)))
        assert np.allclose(np.diff([s["time"] for s in t]), 0.04)
        assert t[-1]["time"] == pytest.approx(r["sim_time"])
        assert len(t) == round(r["sim_time"] / 0.04)
        assert (t[-1]["object_x"], t[-1]["object_y"]) == (r["final_x"], r["final_y"])
        phases = list(dict.fromkeys(s["phase"] for s in t))
        assert phases == ["settle", "approach", "pause", "roll", "return"]
        assert any(s["contact"] for s in t) == r["touched"]
        q = np.array([s["q_l_elbow"] for s in t])
        assert np.ptp(q) > 0.1  # the arm moved [rad]


def test_record_resumes_and_fills_in_trials_collected_without_it(tmp_path):
    out = tmp_path / "run"
    config = parse_config(SMOKE.read_text().replace('"straight", "rake"', '"straight"'))
    run_campaign(config, out, workers=1, progress=False, limit=2)  # without --record
    s = run_campaign(config, out, workers=1, progress=False, limit=1, record=True)
    # the first trial is in RUN without a trajectory: run again, for it alone
    assert s.ran == 1 and len(recorded_trial_ids(out)) == 1 and len(read_trials(out)) == 2
    run_campaign(config, out, workers=1, progress=False, record=True)
    acted = {r["trial_id"] for r in read_trials(out).to_pylist() if r["status"] not in NOT_ATTEMPTED}
    assert len(read_trials(out)) == 4 and recorded_trial_ids(out) == acted and len(acted) >= 3
    assert len(set(read_trials(out).column("trial_id").to_pylist())) == 4


def test_replay_writes_a_video_and_matches_the_stored_trial(recorded, tmp_path, capsys):
    video = tmp_path / "draw.gif"
    tid = "rake-ylego-draw-000"
    code = main(["replay", str(recorded), tid, "--out", str(video), "--size", "96x72",
                 "--fps", "5"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "equals the stored one" in out
    row = [r for r in read_trials(recorded).to_pylist() if r["trial_id"] == tid][0]
    frames, size = read_video(video)
    assert size == (96, 72)
    assert abs(frames - row["sim_time"] * 5) <= 1
    assert f"{frames} frames 96x72" in out


def test_replay_reports_a_mismatch_with_both_positions(recorded, tmp_path, capsys):
    run = tmp_path / "tampered"
    shutil.copytree(recorded, run)
    tid = "straight-ylego-tapFromLeft-000"
    for part in (run / "trials").glob("part-*.parquet"):
        t = pq.read_table(part)
        x = np.array(t.column("final_x").to_numpy(), float)
        x[np.asarray(t.column("trial_id").to_pylist()) == tid] += 0.01
        t = t.set_column(t.schema.get_field_index("final_x"), "final_x", [x])
        pq.write_table(t, part)
    code = main(["replay", str(run), tid, "--out", str(tmp_path / "t.gif"), "--size", "64x48",
                 "--fps", "2", "--no-overlay"])
    out = capsys.readouterr().out
    assert code == 1
    line = [s for s in out.splitlines() if "MISMATCH" in s][0]
    assert "replayed final object position" in line and "stored" in line


@pytest.mark.parametrize("argv, message", [
    (["replay", "{run}", "rake-ylego-drew-000"], "did you mean rake-ylego-draw-000"),
    (["replay", "{run}", "rake-ylego-draw-000", "--out", "x.avi"], "must end in .mp4 or .gif"),
    (["replay", "{run}", "rake-ylego-draw-000", "--camera", "nose", "--out", "n.gif"],
     "unknown camera 'nose'; known: side, eye"),
    (["replay", "/nonexistent", "rake-ylego-draw-000"], "/nonexistent does not exist"),
])
def test_replay_errors_are_one_line(recorded, argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main([a.format(run=recorded) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and message in err
    assert not list(tmp_path.iterdir())  # nothing written


def test_plot_effects_draws_the_paths(recorded, tmp_path, capsys):
    out = tmp_path / "paths.png"
    assert main(["plot-effects", str(recorded), "--paths", "--out", str(out)]) == 0
    ok = sum(r["status"] == "ok" for r in read_trials(recorded).to_pylist())
    assert ok >= 7 and f"{ok} object paths" in capsys.readouterr().out
    assert out.stat().st_size > 10_000


def test_view_without_a_display_says_so_in_one_line(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", "--manipulator", "rake", "--object", "pear"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "needs a display" in err and "icub-aff-sim replay" in err


def test_view_with_a_display_that_does_not_open_says_so_in_one_line():
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "DISPLAY": ":4242"}
    proc = subprocess.run([sys.executable, "-m", "icub_aff_sim.cli", "view", "--manipulator",
                           "stick"], capture_output=True, text=True, timeout=60, env=env)
    assert proc.returncode == 2
    assert proc.stderr.strip() == ("icub-aff-sim view: error: view cannot open the display "
                                   "':4242'; watch a trial with `icub-aff-sim replay RUN "
                                   "TRIAL_ID` instead")


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="Xvfb is absent (Debian: xvfb)")
def test_view_opens_under_xvfb():
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    proc = subprocess.run(
        ["xvfb-run", "-a", "-s", "-screen 0 1024x768x24", sys.executable, "-m",
         "icub_aff_sim.cli", "view", "--manipulator", "straight", "--object", "ylego",
         "--seconds", "1"], capture_output=True, text=True, timeout=90, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "viewer open: straight and ylego" in proc.stdout


def test_progress_in_a_log_is_a_plain_line_every_10_percent():
    log = io.StringIO()  # not a terminal
    with Progress(50, "collect", "trial", enabled=True, stream=log) as bar:
        for i in range(50):
            bar.update(1, {"ok": i + 1})
    lines = log.getvalue().splitlines()
    assert len(lines) == 10 and "\r" not in log.getvalue()
    assert lines[0].startswith("collect: 5/50 (10%)") and "ETA" in lines[0]
    assert lines[-1].startswith("collect: 50/50 (100%)") and lines[-1].endswith("; ok 50")
    assert max(len(s) for s in lines) < 200


def test_progress_prints_every_30_seconds(monkeypatch):
    import icub_aff_sim.core.progress as progress

    clock = [0.0]
    monkeypatch.setattr(progress.time, "monotonic", lambda: clock[0])
    log = io.StringIO()
    bar = Progress(1000, "imagine", "view", stream=log)
    for _ in range(30):  # 3% of the work, 31 s apart each
        clock[0] += 31.0
        bar.update(1)
    assert len(log.getvalue().splitlines()) == 30
    bar.close()
    assert "1000" in log.getvalue().splitlines()[-1]


def test_record_refuses_a_trial_that_no_longer_ends_where_the_run_says(tmp_path):
    from icub_aff_sim.core.errors import DatasetError

    out = tmp_path / "run"
    config = parse_config(SMOKE.read_text().replace('"straight", "rake"', '"straight"'))
    run_campaign(config, out, workers=1, progress=False, limit=1)
    (part,) = (out / "trials").glob("part-*.parquet")
    t = pq.read_table(part)
    t = t.set_column(t.schema.get_field_index("final_y"), "final_y",
                     [np.array(t.column("final_y").to_numpy()) + 0.002])
    pq.write_table(t, part)
    with pytest.raises(DatasetError, match="ended elsewhere than the run says"):
        run_campaign(config, out, workers=1, progress=False, limit=1, record=True)
    assert recorded_trial_ids(out) == set()


def test_a_trial_not_attempted_replays_as_a_still(tmp_path, capsys):
    text = SMOKE.read_text().replace('"straight", "rake"', '"straight"')
    config = tmp_path / "unsafe.toml"  # every object beyond the hand's safety limit x >= -0.51
    config.write_text(text + '[noise]\nhand_region = [-0.60, -0.58, -0.20, -0.19]\n')
    out = tmp_path / "run"
    run_campaign(load_config(config), out, workers=1, progress=False, limit=1)
    (row,) = read_trials(out).to_pylist()
    assert row["status"] == "unsafe"
    video = tmp_path / "still.gif"
    assert main(["replay", str(out), row["trial_id"], "--out", str(video), "--size", "64x48",
                 "--fps", "2"]) == 0
    assert "equals the stored one" in capsys.readouterr().out
    # one second of the scene as it stood; a GIF stores equal frames once, for their
    # summed duration
    from PIL import Image

    with Image.open(video) as im:
        assert im.size == (64, 48) and im.n_frames == 1 and im.info["duration"] == 1000
