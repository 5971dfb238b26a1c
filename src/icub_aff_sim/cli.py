"""The ``icub-aff-sim`` command: one subcommand per stage.

Every IcubAffSimError becomes one line on stderr and exit status 2; a run whose
work partly failed (some views could not be rendered) exits 3 after writing the rest.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

from . import __version__  # noqa: E402
from .errors import ConfigError, IcubAffSimError  # noqa: E402
from .vocabulary import DESCRIPTORS, MANIPULATORS, OBJECTS, SHAPES  # noqa: E402

EXIT_ERROR = 2
EXIT_PARTIAL = 3


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 320x240, got {text!r}") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise argparse.ArgumentTypeError(f"image size must be within 16..4096 px, got {text}")
    return w, h


def _cmd_imagine(args: argparse.Namespace) -> int:
    from .imagination import imagine

    summary = imagine(args.shapes, args.views, args.out, size=args.size, seed=args.seed,
                      progress=not args.quiet)
    total = len(dict.fromkeys(args.shapes)) * args.views
    print(f"rendered {total} views of {len(dict.fromkeys(args.shapes))} shapes in "
          f"{summary.seconds:.1f} s: {len(summary.rows)} silhouettes described, "
          f"{len(summary.failures)} failed")
    print(f"wrote {args.out}/<shape>/NNN.png, views.parquet, views.csv, contact_sheet.png")
    for shape, view, reason in summary.failures:
        print(f"  failed view {shape}/{view:03d}: {reason}", file=sys.stderr)
    if summary.failures:
        print(f"  (listed in {args.out}/view_errors.csv)", file=sys.stderr)
        return EXIT_PARTIAL
    return 0


def _cmd_describe(args: argparse.Namespace) -> int:
    import csv

    from .features import describe_image

    if not 0 <= args.threshold <= 254:
        raise ConfigError(f"--threshold must be within 0..254, got {args.threshold}")
    if args.smooth < 0:
        raise ConfigError(f"--smooth must be 0 (off) or a kernel size in px, got {args.smooth}")
    rows = [(str(path), describe_image(path, args.threshold, args.smooth)) for path in args.images]
    writer = csv.writer(sys.stdout, lineterminator="\n")
    writer.writerow(["image", *DESCRIPTORS])
    for path, d in rows:
        writer.writerow([path, *(f"{d[k]:.6g}" for k in DESCRIPTORS)])
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    import tomllib

    from .imagination import imagine

    try:
        config = tomllib.loads(Path(args.config).read_text())
    except OSError as exc:
        raise ConfigError(f"cannot read config {args.config}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{args.config} is not valid TOML: {exc}") from None
    imagination = config.get("imagination", {})
    views = args.views if args.views is not None else int(imagination.get("views", 12))
    seed = args.seed if args.seed is not None else int(config.get("experiment", {}).get("seed", 0))
    out = Path(args.out)
    views_dir = out / "views"
    print("reproduce: stage 1 of the experiment, the imagination of every shape "
          f"({len(SHAPES)} shapes x {views} views, seed {seed}) into {views_dir}")
    summary = imagine(list(SHAPES), views, views_dir, seed=seed, progress=not args.quiet)
    print(f"rendered {len(SHAPES) * views} views in {summary.seconds:.1f} s; "
          f"{len(summary.failures)} failed; contact sheet: {views_dir / 'contact_sheet.png'}")
    print("not yet built: the campaign of trials, the affordance table, the network and the "
          "report (issues 3 and 4); nothing else was run")
    return EXIT_PARTIAL if summary.failures else 0


def _cmd_collect(args: argparse.Namespace) -> int:
    from .campaign import run_campaign
    from .config import load_config

    config = load_config(args.config)  # every config error surfaces before any work
    summary = run_campaign(config, args.out, workers=args.workers, executor=args.executor,
                           limit=args.limit, progress=not args.quiet)
    counts = ", ".join(f"{k} {v}" for k, v in sorted(summary.counts.items())) or "nothing to do"
    rate = summary.ran / summary.seconds if summary.seconds > 0 else 0.0
    print(f"collect {config.name}: {summary.ran} trials run in {summary.seconds:.1f} s "
          f"({rate:.2f} trials/s), {summary.skipped} already done, of {summary.total}: {counts}")
    print(f"wrote {args.out}/trials/part-*.parquet and {args.out}/manifest.json")
    return 0


def _trials(run: Path):
    from .dataset import read_trials

    if not (Path(run) / "trials").is_dir():
        raise ConfigError(f"{run} is not a run directory (no trials/ folder); run `icub-aff-sim collect` first")
    return read_trials(run)


def _cmd_plot_effects(args: argparse.Namespace) -> int:
    import pyarrow.compute as pc

    from .report import effects_figure

    trials = _trials(args.run)
    ok = trials.filter(pc.equal(trials["status"], "ok")).to_pylist()
    if not ok:
        raise ConfigError(f"{args.run} has no ok trial to plot")
    out = args.out or Path(args.run) / "report" / "effects.png"
    effects_figure(ok, out, title=f"effects of {len(ok)} trials in {args.run}")
    print(f"wrote {out} ({len(ok)} trials)")
    return 0


def _cmd_fidelity(args: argparse.Namespace) -> int:
    from .fidelity import fidelity, format_fidelity

    trials = _trials(args.run)
    print(format_fidelity(fidelity(trials)))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="icub-aff-sim",
        description="A MuJoCo testbed regenerating the iCub hand-to-tool affordance experiment "
        "(Saponaro et al., ICDL-EpiRob 2017): simulated iCub, imagination of silhouettes, "
        "shape descriptors.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser(
        "imagine",
        help="render silhouettes of hand postures, tools or objects from many viewpoints",
        description="Render N viewpoints per shape offscreen (EGL) and describe each silhouette. "
        "Hands and tools: the arm perturbation scheme of the 2017 experiment, seen from above "
        "the hand; objects: on the table, seen from above at varied poses. Writes "
        "DIR/<shape>/NNN.png, DIR/views.parquet, DIR/views.csv and DIR/contact_sheet.png. "
        f"Shapes: {', '.join(SHAPES)}.",
        epilog="example: icub-aff-sim imagine straight arched bent stick rake hook pear ylego "
        "--views 12 --out runs/imagination",
    )
    p.add_argument("shapes", nargs="+", metavar="SHAPE", help="manipulator or object names")
    p.add_argument("--views", type=int, default=12, help="viewpoints per shape (default 12)")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--size", type=_size, default=(320, 240), help="image size WxH (default 320x240)")
    p.add_argument("--seed", type=int, default=0, help="seed of the viewpoint order (default 0)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_imagine)

    p = sub.add_parser(
        "describe",
        help="print the 13 shape descriptors of segmented images as CSV",
        description="Describe real segmented images (PNG or JPEG) the way simulated "
        "silhouettes are described: pixels brighter than --threshold are foreground, the "
        "mask is cleaned by a median filter of --smooth px (compression and segmentation "
        "noise along the edges inflates the perimeter), then the largest external contour "
        "is described. One CSV row per image on stdout.",
        epilog="example: icub-aff-sim describe runs/imagination/pear/*.png --smooth 0",
    )
    p.add_argument("images", nargs="+", type=Path, metavar="IMAGE")
    p.add_argument("--threshold", type=int, default=20, help="foreground if brighter (default 20)")
    p.add_argument("--smooth", type=int, default=5, help="median filter size in px, 0 = off (default 5)")
    p.set_defaults(func=_cmd_describe)

    p = sub.add_parser(
        "collect",
        help="run a campaign of trials headless, in parallel, resumably",
        description="Run every trial of an experiment config (manipulators x objects x "
        "actions x repetitions): the iCub acts through mink IK on the simulated table, the "
        "object displacement is measured. Trials have stable ids and seeds, so any number of "
        "workers gives the same table; killing the command (even kill -9) and running it "
        "again finishes the campaign. Writes OUT/trials/part-*.parquet and OUT/manifest.json; "
        "refuses an OUT that holds another experiment.",
        epilog="example: icub-aff-sim collect --config experiments/paper.toml --out runs/paper "
        "--workers 2",
    )
    p.add_argument("--config", type=Path, required=True, help="experiment config (TOML)")
    p.add_argument("--out", type=Path, required=True, help="run directory")
    p.add_argument("--workers", type=int, default=max(1, os.cpu_count() or 1),
                   help="worker processes or Ray actors (default: all CPUs)")
    p.add_argument("--executor", choices=("local", "ray"), default="local",
                   help="local processes (default) or Ray tasks (pip install -e '.[ray]')")
    p.add_argument("--limit", type=int, default=None, help="run at most N of the remaining trials")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_collect)

    p = sub.add_parser(
        "plot-effects",
        help="draw the effects of a run, one panel per manipulator (the paper's Figure 3)",
        description="Scatter of every ok trial's effect (dx, dy) [m], one panel per "
        "manipulator, coloured by action, seen from above with the robot at the bottom.",
        epilog="example: icub-aff-sim plot-effects runs/paper",
    )
    p.add_argument("run", type=Path, help="run directory")
    p.add_argument("--out", type=Path, default=None, help="PNG path (default RUN/report/effects.png)")
    p.set_defaults(func=_cmd_plot_effects)

    p = sub.add_parser(
        "fidelity",
        help="simulated effects per cell beside the real iCub's, with an agreement count",
        description="Per manipulator x object x action: the simulated mean and sd of (dx, dy) "
        "beside the real iCub's (2017 datasets). A cell agrees when the mean along the "
        "action's main axis (y for taps, x for push and draw) has the real sign and class "
        "(moving: |mean| >= 2.5 cm).",
        epilog="example: icub-aff-sim fidelity runs/paper",
    )
    p.add_argument("run", type=Path, help="run directory")
    p.set_defaults(func=_cmd_fidelity)

    p = sub.add_parser(
        "reproduce",
        help="run the whole experiment into a run directory (today: the imagination stage)",
        description="Regenerate the experiment into OUT. Implemented so far: the imagination "
        "of every manipulator and object into OUT/views/. The campaign, learning and report "
        "stages are not built yet and are reported as such.",
        epilog="example: icub-aff-sim reproduce --out runs/paper",
    )
    p.add_argument("--config", type=Path, default=Path("experiments/paper.toml"),
                   help="experiment config (default experiments/paper.toml)")
    p.add_argument("--out", type=Path, required=True, help="run directory")
    p.add_argument("--views", type=int, default=None,
                   help="viewpoints per shape (default: the config's [imagination] views)")
    p.add_argument("--seed", type=int, default=None,
                   help="seed (default: the config's [experiment] seed)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_reproduce)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except IcubAffSimError as exc:
        print(f"icub-aff-sim {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(f"icub-aff-sim {args.command}: interrupted", file=sys.stderr)
        return 130


__all__ = ["main", "build_parser", "MANIPULATORS", "OBJECTS"]


if __name__ == "__main__":
    sys.exit(main())
