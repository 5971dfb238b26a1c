"""Replay 12 trials of a run, across every manipulator and action, into MP4 videos: each
video is read back (frame count and size, by imageio's ffmpeg reader) and each replayed
final object position compared with the stored one.

Run: ``python benchmarks/replay_check.py RUN [--out DIR] [--size 320x240] [--fps 25]``
(RUN: a `reproduce` of experiments/paper.toml). Prints one line per trial and the time
per simulated second; exit status 1 when a video or a position does not match.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

from icub_aff_sim.pipeline.replay import read_video, replay_trial  # noqa: E402
from icub_aff_sim.storage.tables import read_trials  # noqa: E402

#: (manipulator, action) pairs: every manipulator twice, every action three times.
PAIRS = [("straight", "tapFromRight"), ("straight", "tapFromLeft"), ("arched", "draw"),
         ("arched", "push"), ("bent", "tapFromRight"), ("bent", "draw"),
         ("stick", "tapFromLeft"), ("stick", "push"), ("rake", "draw"),
         ("rake", "tapFromRight"), ("hook", "push"), ("hook", "tapFromLeft")]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--size", default="320x240")
    parser.add_argument("--fps", type=float, default=25.0)
    args = parser.parse_args()
    w, h = (int(v) for v in args.size.split("x"))
    out = args.out or Path(tempfile.mkdtemp())
    trials = {r["trial_id"]: r for r in read_trials(args.run).to_pylist()}
    bad = 0
    sim = wall = 0.0
    for i, (man, action) in enumerate(PAIRS):
        obj = ("pear", "ylego")[i % 2]
        tid = f"{man}-{obj}-{action}-{i % 10:03d}"
        row = trials[tid]
        t = time.perf_counter()
        s = replay_trial(args.run, tid, out / f"{tid}.mp4", size=(w, h), fps=args.fps)
        seconds = time.perf_counter() - t
        frames, size = read_video(s.path)
        expected = math.ceil(row["sim_time"] * args.fps - 1e-6) if row["status"] == "ok" else None
        video_ok = frames == s.frames and size == (w, h) and (
            expected is None or abs(frames - expected) <= 1)
        bad += (not video_ok) + (not s.matches)
        sim += row["sim_time"]
        wall += seconds
        print(f"{tid:32s} {row['status']:8s} {row['sim_time']:4.1f} s sim -> {frames:3d} frames "
              f"{size[0]}x{size[1]} read back {'ok' if video_ok else 'WRONG'}, "
              f"{seconds:5.1f} s wall; {s.verdict()}", flush=True)
    print(f"{len(PAIRS) - 0} trials, {bad} problems; {wall / sim:.2f} wall s per simulated s "
          f"(scene build included); videos in {out}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
