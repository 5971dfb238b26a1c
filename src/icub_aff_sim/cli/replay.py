"""The commands that show a trial or a scene: replay one as a video or a Rerun recording,
export trials to a Rerun recording, or open the viewer."""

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
    camera of the scene. With --rerun, the trial, simulated again, goes to a Rerun
    recording instead (and to a video too when --out is given): see export-rerun.

    example: icub-aff-sim replay runs/paper rake-pear-draw-000 --out draw.mp4
    """
    from ..pipeline.film import check_video_path
    from ..pipeline.replay import replay_trial, run_config, stored_trial
    from ..storage.rundir import check_output_file

    run = require_run(args.run)
    run_config(run)  # an imported run, a config that does not match its hash
    stored_trial(run, args.trial_id)  # an empty or unknown id, before the --out it names
    if args.rerun is not None:
        from ..pipeline.rrd import check_rrd_path, import_rerun

        import_rerun()
        check_rrd_path(args.rerun, "--rerun")
        if args.out is None:
            return _record(run, [args.trial_id], args.rerun, args.size, True, quiet=True)
    out = check_video_path(args.out or Path(f"{args.trial_id}.mp4"))
    check_output_file(out)  # before the clip is rendered
    if args.rerun is not None:
        _record(run, [args.trial_id], args.rerun, args.size, True, quiet=True)
    s = replay_trial(run, args.trial_id, out, camera=args.camera, size=args.size,
                     fps=args.fps, overlay=not args.no_overlay)
    phases = ", ".join(f"{k} {v}" for k, v in s.phases.items())
    print(f"wrote {s.path}: {s.frames} frames {s.size[0]}x{s.size[1]} at {args.fps:g} fps "
          f"({phases}) in {s.seconds:.1f} s")
    print(f"{s.trial_id}: {s.verdict()}")
    return 0 if s.matches else 1


def _record(run, trial_ids, out, size, simulate, quiet) -> int:
    from ..pipeline.rrd import record_trials

    s = record_trials(run.root, trial_ids, out, size=size, simulate=simulate, progress=not quiet)
    frames = sum(t.frames for t in s.trials)
    sources = ", ".join(f"{k} {v}" for k, v in
                        {k: sum(t.source == k for t in s.trials) for k in ("recorded", "simulated")}.items() if v)
    print(f"wrote {s.path}: {len(s.trials)} trials ({sources}), {frames} control periods, "
          f"{s.bytes / 1e6:.1f} MB in {s.seconds:.1f} s; open it with `rerun {s.path}`")
    return 0


def _cmd_export_rerun(args: argparse.Namespace) -> int:
    """Write trials of a run into one Rerun recording (.rrd).

    Each trial goes under TRIAL_ID/ from simulated time 0, at every control period (25 Hz):
    every body of the scene as its mesh with its pose, the object's path, the contacts,
    the action's phase and the robot's eye image. A trial comes from its recorded
    trajectory (collect --record) when the run holds one, else it is simulated again from
    its seed (--simulate: always). No TRIAL_ID: every trial the run recorded. Open the file
    with `rerun FILE.rrd` or the web viewer; needs rerun-sdk (pip install
    'icub-aff-sim[rerun]').

    example: icub-aff-sim export-rerun runs/paper rake-pear-draw-000 --out draw.rrd
    """
    from ..pipeline.replay import run_config, stored_trial
    from ..pipeline.rrd import check_rrd_path, import_rerun
    from ..sim.trajectory_table import recorded_trial_ids

    import_rerun()
    run = require_run(args.run)
    run_config(run)
    ids = list(dict.fromkeys(args.trial_ids))
    if not ids:
        ids = sorted(recorded_trial_ids(run))
        if not ids:
            raise ConfigError(f"{args.run} has no recorded trajectories: name the trials to "
                              "simulate again (TRIAL_ID ...), or collect with --record")
    for tid in ids:
        stored_trial(run, tid)  # an unknown id, before the file is written
    check_rrd_path(args.out)
    return _record(run, ids, args.out, args.size, True if args.simulate else None, args.quiet)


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
    p.add_argument("--rerun", action=PathArg, default=None, metavar="FILE.rrd",
                   help="write the trial as a Rerun recording (the video only with --out too)")

    p = add_command(sub, "export-rerun", _cmd_export_rerun, run=True)
    p.add_argument("trial_ids", nargs="*", metavar="TRIAL_ID",
                   help="trials to export (default: every trial with a recorded trajectory)")
    p.add_argument("--out", action=PathArg, required=True, metavar="FILE.rrd",
                   help="the recording to write")
    p.add_argument("--size", type=image_size, default=(320, 240),
                   help="eye image size WxH (default 320x240)")
    p.add_argument("--simulate", action="store_true",
                   help="simulate every trial again, even those with a recorded trajectory")
    p.add_argument("--quiet", action="store_true", help="no progress bar")

    p = add_command(sub, "view", _cmd_view)
    p.add_argument("--manipulator", required=True, help=f"one of {', '.join(MANIPULATORS)}")
    p.add_argument("--object", default=None, help=f"one of {', '.join(OBJECTS)} (default none)")
    p.add_argument("--seconds", type=float, default=None,
                   help="close the viewer after this long (default: when its window closes)")
