"""The commands that show a trial or a scene: replay one as a video, or open the viewer."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ..core.errors import ConfigError
from ..core.names import MANIPULATORS, OBJECTS
from .options import PathArg, add_command, image_size, require_run


def _fps(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected frames per second, got {text!r}") from None
    if not 0 < value <= 25:
        raise argparse.ArgumentTypeError(f"--fps must be within (0, 25] (the control rate), got {text}")
    return value


def _cmd_replay(args: argparse.Namespace) -> int:
    """Re-simulate one trial of a run and write it as a video.

    Run trial TRIAL_ID of RUN again from the run's config and the trial's seed (a trial
    depends on nothing else), render it offscreen (EGL) and write an MP4 or GIF. The
    replayed final object position is compared with the stored one (exactly: float64)
    and the verdict printed; exit status 1 on a mismatch (both positions are shown).
    Cameras: side (default, from the robot's left front), eye (the robot's eye), or any
    camera of the scene.

    example: icub-aff-sim replay runs/paper rake-pear-draw-000 --out draw.mp4
    """
    from ..pipeline.film import check_video_path
    from ..pipeline.replay import replay_trial, run_config, stored_trial
    from ..storage.rundir import check_output_file

    run = require_run(args.run)
    run_config(run)  # an imported run, a config that does not match its hash
    stored_trial(run, args.trial_id)  # an empty or unknown id, before the --out it names
    out = check_video_path(args.out or Path(f"{args.trial_id}.mp4"))
    check_output_file(out)  # before the clip is rendered
    s = replay_trial(run, args.trial_id, out, camera=args.camera, size=args.size,
                     fps=args.fps, overlay=not args.no_overlay)
    phases = ", ".join(f"{k} {v}" for k, v in s.phases.items())
    print(f"wrote {s.path}: {s.frames} frames {s.size[0]}x{s.size[1]} at {args.fps:g} fps "
          f"({phases}) in {s.seconds:.1f} s")
    print(f"{s.trial_id}: {s.verdict()}")
    return 0 if s.matches else 1


def _cmd_view(args: argparse.Namespace) -> int:
    """Open the interactive MuJoCo viewer on a scene at the home pose.

    mujoco.viewer on the scene of a manipulator (and an object on the table), the arm at
    its home pose, the physics running in real time. Needs a display; on a headless
    machine use `replay`.

    example: icub-aff-sim view --manipulator rake --object pear
    """
    import math

    from ..pipeline.replay import view

    if args.seconds is not None and not (math.isfinite(args.seconds) and args.seconds > 0):
        raise ConfigError(f"--seconds must be a time > 0 s (or left out: until the window "
                          f"closes), got {args.seconds}")

    def opened():
        print(f"viewer open: {args.manipulator}" + (f" and {args.object}" if args.object else "")
              + " at the home pose; close the window to quit", flush=True)

    view(args.manipulator, args.object, seconds=args.seconds, on_open=opened)
    # the viewer's GLFW state and MuJoCo's EGL teardown crash the interpreter's
    # finalisation now and then (segfault after the window closed): nothing is left to
    # write, so leave without it
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def add_parsers(sub) -> None:
    p = add_command(sub, "replay", _cmd_replay, run=True)
    p.add_argument("trial_id", metavar="TRIAL_ID", help="e.g. rake-pear-draw-000")
    p.add_argument("--out", action=PathArg, default=None,
                   help="FILE.mp4 or FILE.gif (default ./TRIAL_ID.mp4)")
    p.add_argument("--camera", default="side", help="side (default), eye or a scene camera name")
    p.add_argument("--size", type=image_size, default=(320, 240), help="frame size WxH (default 320x240)")
    p.add_argument("--fps", type=_fps, default=25.0,
                   help="frames per simulated second, at most 25 (default 25: real time)")
    p.add_argument("--no-overlay", action="store_true",
                   help="no text (trial, phase, time) and no object path")

    p = add_command(sub, "view", _cmd_view)
    p.add_argument("--manipulator", required=True, help=f"one of {', '.join(MANIPULATORS)}")
    p.add_argument("--object", default=None, help=f"one of {', '.join(OBJECTS)} (default none)")
    p.add_argument("--seconds", type=float, default=None,
                   help="close the viewer after this long (default: when its window closes)")
