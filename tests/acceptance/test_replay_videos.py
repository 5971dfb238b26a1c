"""Replay to video across the paper's design: 12 trials, every manipulator twice and every
action three times, each written as an MP4, read back (frame count and size, by imageio's
ffmpeg reader) and its replayed final object position compared with the stored one."""

import math
from pathlib import Path

import pytest

from icub_aff_sim.config import load_config
from icub_aff_sim.pipeline.campaign import run_campaign
from icub_aff_sim.pipeline.film import read_video
from icub_aff_sim.pipeline.replay import replay_trial
from icub_aff_sim.storage.tables import read_trials

ROOT = Path(__file__).parents[2]
#: (manipulator, action) pairs: every manipulator twice, every action three times.
PAIRS = [("straight", "tapFromRight"), ("straight", "tapFromLeft"), ("arched", "draw"),
         ("arched", "push"), ("bent", "tapFromRight"), ("bent", "draw"),
         ("stick", "tapFromLeft"), ("stick", "push"), ("rake", "draw"),
         ("rake", "tapFromRight"), ("hook", "push"), ("hook", "tapFromLeft")]
SIZE, FPS = (320, 240), 25.0


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    """The paper's design and noise at one repetition (48 trials), two workers."""
    text = (ROOT / "experiments" / "paper.toml").read_text()
    assert "repetitions = 10" in text
    config = tmp_path_factory.mktemp("cfg") / "paper-1.toml"
    config.write_text(text.replace("repetitions = 10", "repetitions = 1"))
    run = tmp_path_factory.mktemp("paper-1")
    run_campaign(load_config(config), run, workers=2, progress=False)
    return run


@pytest.mark.slow
def test_twelve_replays_read_back_and_end_where_the_trials_did(paper_run, tmp_path):
    """12 of 12 videos read back with the frame count of the simulated time (x 25 fps,
    within one frame) and 320x240; 12 of 12 replayed final positions equal to the stored."""
    trials = {r["trial_id"]: r for r in read_trials(paper_run).to_pylist()}
    problems = []
    for i, (man, action) in enumerate(PAIRS):
        tid = f"{man}-{('pear', 'ylego')[i % 2]}-{action}-000"
        row = trials[tid]
        s = replay_trial(paper_run, tid, tmp_path / f"{tid}.mp4", size=SIZE, fps=FPS)
        frames, size = read_video(s.path)
        if row["status"] == "ok":
            expected = math.ceil(row["sim_time"] * FPS - 1e-6)
            if abs(frames - expected) > 1:
                problems.append(f"{tid}: {frames} frames, expected {expected}")
        if frames != s.frames or size != SIZE:
            problems.append(f"{tid}: read back {frames} frames {size}, wrote {s.frames} {SIZE}")
        if not s.matches:
            problems.append(f"{tid}: {s.verdict()}")
    assert not problems, "\n".join(problems)
