"""The commands of a campaign's trials: collect them, draw their effects, compare them
(and a run's views) with the real robot's, and reproduce the whole experiment."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..core.errors import ConfigError
from .options import DEFAULT_WORKERS, PathArg, add_command, check_counts, require_run


def _cmd_reproduce(args: argparse.Namespace) -> int:
    """Run the whole experiment into a run directory and write a report.

    Regenerate the 2017 experiment into OUT: the imagination of every shape (OUT/views),
    the campaign of trials (OUT/trials), the affordance table, the networks
    (OUT/models), the evaluation (OUT/report/metrics.json), the published plain-text
    export (OUT/published) and OUT/report/report.md with its figures. Every stage reuses
    what OUT already holds, so an interrupted run is finished by the same command.

    example: icub-aff-sim reproduce --config experiments/paper.toml --out runs/paper
    """
    from ..config import load_config
    from ..storage.rundir import RunDir, check_output_dir

    load_config(args.config)  # config errors first, then the lock, then the heavy imports
    check_counts(args)
    check_output_dir(args.out)
    if args.real is not None:
        from ..storage.published import check_real_path

        check_real_path(args.real)
    with RunDir(args.out).lock("reproduce"):
        from ..pipeline.reproduce import reproduce

        summary = reproduce(args.config, args.out, workers=args.workers, progress=not args.quiet,
                            real=args.real)
    for name, what in summary.stages.items():
        print(f"{name}: {what}")
    print(f"wrote {summary.report} in {summary.seconds:.0f} s")
    return 0


def _cmd_collect(args: argparse.Namespace) -> int:
    """Run a campaign of trials headless, in parallel, resumably.

    Run every trial of an experiment config (manipulators x objects x actions x
    repetitions): the iCub acts through mink IK on the simulated table, the object
    displacement is measured. Trials have stable ids and seeds, so any number of workers
    gives the same table; killing the command (even kill -9) and running it again
    finishes the campaign. Writes OUT/trials/part-*.parquet and OUT/manifest.json;
    refuses an OUT that holds another experiment.

    example: icub-aff-sim collect --config experiments/paper.toml --out runs/paper --workers 2
    """
    from ..config import flush_every, load_config
    from ..storage.rundir import RunDir, check_output_dir

    config = load_config(args.config)  # every config error surfaces before any work
    check_counts(args)  # and every option's, before the lock file is made
    flush_every()
    check_output_dir(args.out)
    # the lock before the simulator's imports: a second collect is refused at once
    with RunDir(args.out).lock("collect"):
        from ..pipeline.campaign import run_campaign

        summary = run_campaign(config, args.out, workers=args.workers, executor=args.executor,
                               limit=args.limit, progress=not args.quiet, record=args.record)
    counts = ", ".join(f"{k} {v}" for k, v in sorted(summary.counts.items())) or "nothing to do"
    rate = summary.ran / summary.seconds if summary.seconds > 0 else 0.0
    print(f"collect {config.name}: {summary.ran} trials run in {summary.seconds:.1f} s "
          f"({rate:.2f} trials/s), {summary.skipped} already done, of {summary.total}: {counts}")
    print(f"wrote {args.out}/trials/part-*.parquet and {args.out}/manifest.json")
    if args.record:
        print(f"wrote {args.out}/trajectories/part-*.parquet (25 Hz, every attempted trial)")
    return 0


def _cmd_plot_effects(args: argparse.Namespace) -> int:
    """Draw the effects of a run, one panel per manipulator (the paper's Figure 3).

    Scatter of every ok trial's effect (dx, dy) [m], one panel per manipulator, coloured
    by action, seen from above with the robot at the bottom.

    example: icub-aff-sim plot-effects runs/paper
    """

    from ..analysis.figures import effects_figure
    from ..storage.rundir import check_output_file
    from ..storage.schema import ok_trials

    run = require_run(args.run)
    out = args.out or run.writable(run.effects_figure)
    check_output_file(out)
    trials = run.trials()
    ok = ok_trials(trials).to_pylist()
    if not ok:
        raise ConfigError(f"{args.run} has no ok trial to plot")
    paths = None
    if args.paths:
        from ..sim.trajectory_table import read_trajectories

        table = read_trajectories(run, [r["trial_id"] for r in ok])
        if table.num_rows == 0:
            raise ConfigError(f"{args.run} has no trajectories; collect with --record first")
        import numpy as np

        ids = np.asarray(table.column("trial_id").to_pylist(), dtype=object)
        xy = np.column_stack([table.column("object_x").to_numpy(), table.column("object_y").to_numpy()])
        starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
        paths = {ids[a]: xy[a:b] for a, b in zip(starts, np.r_[starts[1:], len(ids)], strict=True)}
    effects_figure(ok, out, title=f"effects of {len(ok)} trials in {args.run}", paths=paths)
    drawn = f", {len(paths)} object paths" if paths is not None else ""
    print(f"wrote {out} ({len(ok)} trials{drawn})")
    return 0


def _cmd_fidelity(args: argparse.Namespace) -> int:
    """Simulated effects per cell beside the real iCub's, with an agreement count.

    Per manipulator x object x action: the simulated mean and sd of (dx, dy) beside the
    real iCub's (2017 datasets). A cell agrees when the mean along the action's main
    axis (y for taps, x for push and draw) has the real sign and class (moving: |mean|
    >= 2.5 cm). Beside them, each cell's spread ratio (sim sd / real sd, dx and dy; the
    real sds are population sds) and the median ratio for hands and for tools.

    With --against-views REAL (an imported real run), the tool views' yardstick: the
    hand-trained network's strict tool selection and its accuracy on the tool rows, on
    RUN's trials, with RUN's tool views and with the real robot's swapped in for them,
    averaged over learning seeds 0..N-1 (docs/real-data.md).

    example: icub-aff-sim fidelity runs/paper --views runs/paper --against-views runs/real
    """
    from ..analysis.fidelity import fidelity, format_fidelity

    if args.run is None and args.views is None:
        raise ConfigError("give a run directory, --views RUN_OR_VIEWS_DIR, or both")
    yardstick = _yardstick(args)  # every input checked before anything is printed
    if args.json:
        import json

        print(json.dumps(yardstick.to_json(), indent=2))
        return 0
    if args.real_views is not None and args.views is None:
        raise ConfigError("--real-views compares the hands of --views: give --views too")
    for path, flag in ((args.views, "--views"), (args.real_views, "--real-views")):
        if path is not None:
            _views_table_in(path, flag)  # every input checked before anything is printed
    run = None if args.run is None else require_run(args.run)
    if run is not None:
        print(format_fidelity(fidelity(run.trials()), include_missing=args.all))
    if args.views is not None:
        if args.run is not None:
            print()
        print(_view_fidelity_text(args.views))
    if args.real_views is not None:
        print()
        print(_hand_distances_text(args.views, args.real_views))
    if yardstick is not None:
        from ..analysis.report import view_yardstick_text

        print()
        print(view_yardstick_text(yardstick))
    return 0


#: --seeds at most: each seed trains one hand network (about a second on the paper's run)
MAX_YARDSTICK_SEEDS = 100


def _yardstick(args: argparse.Namespace):
    """The yardstick of --against-views (None without it), its options checked first."""
    if args.against_views is None:
        for flag, given in (("--json", args.json), ("--seeds", args.seeds is not None)):
            if given:
                raise ConfigError(f"{flag} goes with --against-views REAL: give it too")
        return None
    if args.run is None:
        raise ConfigError("--against-views measures RUN's tool views on RUN's trials: give RUN")
    seeds = 5 if args.seeds is None else args.seeds
    if not 1 <= seeds <= MAX_YARDSTICK_SEEDS:
        raise ConfigError(f"--seeds must be within 1..{MAX_YARDSTICK_SEEDS} (learning seeds "
                          f"0..N-1), got {seeds}")
    from ..learning.view_swap import check_real_run, view_yardstick

    run = require_run(args.run)
    check_real_run(args.against_views)
    return view_yardstick(run, args.against_views, seeds=range(seeds))


def _views_table_in(path: Path, flag: str = "--views") -> Path:
    """The views table of PATH: a run's, or that of a folder imagine wrote."""
    from ..storage.rundir import ViewsDir

    path = Path(path)
    if not path.exists():
        raise ConfigError(f"{flag} {path} does not exist: give a run or a folder `icub-aff-sim "
                          "imagine` wrote")
    if not path.is_dir():
        raise ConfigError(f"{flag} {path} is a file, not a run or views directory")
    table = ViewsDir.of(path).table
    if not table.exists():
        raise ConfigError(f"{flag} {path} holds no views.parquet (nor views/views.parquet); run "
                          "`icub-aff-sim imagine ... --out DIR` first")
    return table


def _hand_distances_text(views: Path, real_views: Path) -> str:
    """The hands of VIEWS against those of REAL_VIEWS in all 12 network descriptors."""
    from ..analysis.fidelity import format_hand_view_distances, hand_view_distances
    from ..storage.schema import read_views

    rows = hand_view_distances(read_views(_views_table_in(views)),
                               read_views(_views_table_in(real_views, "--real-views")))
    if not rows:
        raise ConfigError(f"{views} and {real_views} have no hand posture in common")
    return format_hand_view_distances(rows)


def _view_fidelity_text(path: Path) -> str:
    """The descriptor table of the views in PATH (a run, or a folder imagine wrote)."""
    from ..analysis.fidelity import format_view_fidelity, view_fidelity
    from ..storage.schema import read_views

    table = _views_table_in(path)
    rows = view_fidelity(read_views(table))
    if not rows:
        raise ConfigError(f"{table} has no views of a shape with published descriptors")
    return format_view_fidelity(rows)


def add_parsers(sub) -> None:
    from ..config import builtin_experiments

    p = add_command(sub, "collect", _cmd_collect)
    p.add_argument("--config", action=PathArg, required=True,
                   help="experiment config: a TOML file, or a built-in one by name "
                   f"({', '.join(builtin_experiments())})")
    p.add_argument("--out", action=PathArg, required=True, help="run directory")
    p.add_argument("--workers", type=int, default=DEFAULT_WORKERS,
                   help="worker processes or Ray actors (default: all CPUs, at most 64)")
    p.add_argument("--executor", choices=("local", "ray"), default="local",
                   help="local processes (default) or Ray tasks (pip install -e '.[ray]')")
    p.add_argument("--limit", type=int, default=None, help="run at most N of the remaining trials")
    p.add_argument("--record", action="store_true",
                   help="also write per-step trajectories (25 Hz: time, phase, torso and arm "
                   "joints, effector and object poses, contact) to OUT/trajectories/; trials "
                   "already in OUT without one are simulated again for it")
    p.add_argument("--quiet", action="store_true", help="no progress bar")

    p = add_command(sub, "plot-effects", _cmd_plot_effects, run=True)
    p.add_argument("--out", action=PathArg, default=None, help="PNG path (default RUN/report/effects.png)")
    p.add_argument("--paths", action="store_true",
                   help="draw each trial's object path from RUN/trajectories (collect --record)")

    p = add_command(sub, "fidelity", _cmd_fidelity)
    p.add_argument("run", action=PathArg, nargs="?", default=None, help="run directory")
    p.add_argument("--all", action="store_true", help="also list real cells the run has no trial for")
    views_help = {
        "--views": "also (or only) compare the views' descriptor means with the published means "
        "and spreads: distance in published sd; within tolerance: hands within 0.05, tools "
        "and objects within 1 sd",
        "--real-views": "with --views: also compare its hand postures with these (e.g. an "
        "imported real run) in all 12 descriptors the network reads, in the real hand views' "
        "pooled sd"}
    for flag, text in views_help.items():
        p.add_argument(flag, action=PathArg, default=None, metavar="RUN_OR_VIEWS_DIR", help=text)
    p.add_argument("--against-views", action=PathArg, default=None, metavar="REAL",
                   help="the tool views' yardstick: RUN's trials with its own tool views and with "
                   "those of REAL (an imported real run, `icub-aff-sim import-published`) swapped "
                   "in; the hand-trained network's strict selection and accuracy on the tools "
                   "with each")
    p.add_argument("--seeds", type=int, default=None, metavar="N",
                   help="with --against-views: average over learning seeds 0..N-1 (default 5)")
    p.add_argument("--json", action="store_true",
                   help="with --against-views: print only the yardstick, as JSON")

    p = add_command(sub, "reproduce", _cmd_reproduce)
    p.add_argument("--config", action=PathArg, default=Path("experiments/paper.toml"),
                   help="experiment config: a TOML file, or a built-in one by name (default: "
                   "experiments/paper.toml, the built-in paper outside a checkout)")
    p.add_argument("--out", action=PathArg, required=True, help="run directory")
    p.add_argument("--workers", type=int, default=DEFAULT_WORKERS,
                   help="worker processes for the campaign (default: all CPUs, at most 64)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("--real", action=PathArg, default=None, metavar="PATH",
                   help="the real robot's data (a published-format folder, imported into "
                   "OUT/real, or an imported run): adds the transfer from this simulated run to "
                   "it, section 'From simulation to the real robot' of report.md")
