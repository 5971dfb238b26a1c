"""The commands of silhouettes: imagine renders them, describe measures real ones."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..core.errors import ConfigError
from ..core.names import DESCRIPTORS, SHAPES
from .options import EXIT_ERROR, EXIT_PARTIAL, PathArg, add_command, image_size, require_run


def _views(text: str) -> int | str:
    if text == "published":
        return text
    try:
        return int(text)  # imagine checks the count (one-line error, exit 2)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a count or 'published', got {text!r}") from None


def _cmd_imagine(args: argparse.Namespace) -> int:
    """Render silhouettes of hand postures, tools or objects from many viewpoints.

    Render the viewpoints of each shape offscreen (EGL) from the robot's left eye (iKin's
    eye chain, the iCub camera's intrinsics) and describe each silhouette. Hands: the
    published arm perturbations of the 2017 imagination, head at the logged joints (neck
    pitch -30, yaw +30); tools: held over the table as in the trials, or up pointing
    toward the eye; objects: on the table at the trials' positions; the head looks at
    tools and objects. Writes
    DIR/<shape>/NNN.png, DIR/views.parquet, DIR/views.csv and DIR/contact_sheet.png;
    with --rerun, also a Rerun recording of each view's silhouette and descriptors.

    example: icub-aff-sim imagine straight arched bent stick rake hook pear ylego lemon
    wball --out runs/imagination
    """
    from ..config import MAX_SEED
    from ..models.catalog import ToolCatalog
    from ..pipeline.imagine import imagine, write_imagination
    from ..storage.rundir import check_output_dir
    from ..vision.view_plan import check_views

    check_views(args.views)
    if not 0 <= args.seed <= MAX_SEED:
        raise ConfigError(f"--seed must be within 0..{MAX_SEED} (64 bits), got {args.seed}")
    check_output_dir(args.out)
    if args.rerun is not None:
        from ..pipeline.rrd import check_rrd_path, import_rerun

        import_rerun()
        check_rrd_path(args.rerun, "--rerun")
    if args.run is not None:
        _require_tools(args.run)
    for shape in dict.fromkeys(args.shapes):  # a folder per shape, checked before rendering
        check_output_dir(args.out / shape)

    summary = imagine(args.shapes, args.views, size=args.size, seed=args.seed,
                      progress=not args.quiet, catalog=ToolCatalog.of_run(args.run))
    write_imagination(summary, args.out)
    total = len(summary.views)
    print(f"rendered {total} views of {len(dict.fromkeys(args.shapes))} shapes in "
          f"{summary.seconds:.1f} s: {len(summary.rows)} silhouettes described, "
          f"{len(summary.failures)} failed")
    print(f"wrote {args.out}/<shape>/NNN.png, views.parquet, views.csv, contact_sheet.png")
    if args.rerun is not None:
        from ..pipeline.rrd import record_views

        size = record_views(summary, args.rerun)
        print(f"wrote {args.rerun}: {total} views, {size / 1e6:.1f} MB; open it with "
              f"`rerun {args.rerun}`")
    for shape, view, reason in summary.failures:
        print(f"  failed view {shape}/{view:03d}: {reason}", file=sys.stderr)
    if summary.failures:
        print(f"  (listed in {args.out}/view_errors.csv)", file=sys.stderr)
        return EXIT_PARTIAL
    return 0


def _require_tools(path: Path) -> None:
    """imagine --run: a run whose generated tools can be named (else it would be ignored)."""
    run = require_run(path, "--run")
    if not run.tools_dir.is_dir():
        raise ConfigError(f"--run {path} has no generated tools ({run.tools_dir}; a campaign "
                          "with [tool_family] makes them): give such a run, or leave --run out")


def _cmd_describe(args: argparse.Namespace) -> int:
    """Print the 13 shape descriptors of segmented images as CSV.

    Describe real segmented images (PNG or JPEG) the way simulated silhouettes are
    described: pixels brighter than --threshold are foreground, the mask is cleaned by a
    median filter of --smooth px (compression and segmentation noise along the edges
    inflates the perimeter), then the largest external contour is described. One CSV row
    per image on stdout.

    example: icub-aff-sim describe runs/imagination/pear/*.png --smooth 0
    """
    import csv

    from ..vision.features import MAX_SMOOTH, describe_image

    if not 0 <= args.threshold <= 254:
        raise ConfigError(f"--threshold must be within 0..254, got {args.threshold}")
    if not 0 <= args.smooth <= MAX_SMOOTH:
        raise ConfigError(f"--smooth must be 0 (off) or a kernel size in px of at most "
                          f"{MAX_SMOOTH} (a third of a 240 px image: wider erases the shape), "
                          f"got {args.smooth}")
    from ..core.errors import FeatureError

    writer = csv.writer(sys.stdout, lineterminator="\n")
    writer.writerow(["image", *DESCRIPTORS])
    failed = 0
    for path in args.images:  # a bad image is reported by name; the others go on
        try:
            d = describe_image(path, args.threshold, args.smooth)
        except FeatureError as exc:
            failed += 1
            said = str(exc) if str(path) in str(exc) else f"{path}: {exc}"
            print(f"icub-aff-sim describe: error: {said}", file=sys.stderr)
            continue
        writer.writerow([str(path), *(f"{d[k]:.6g}" for k in DESCRIPTORS)])
    if failed:
        return EXIT_ERROR if failed == len(args.images) else EXIT_PARTIAL
    return 0


def add_parsers(sub) -> None:
    p = add_command(sub, "imagine", _cmd_imagine, more=f"Shapes: {', '.join(SHAPES)}.")
    p.add_argument("shapes", nargs="+", metavar="SHAPE", help="manipulator or object names")
    p.add_argument("--views", type=_views, default="published",
                   help="viewpoints per shape, or 'published' (default): the published arm "
                   "perturbations of each hand posture (15, 15, 13), 12-13 per tool and object")
    p.add_argument("--out", action=PathArg, required=True, help="output folder")
    p.add_argument("--size", type=image_size, default=(320, 240), help="image size WxH (default 320x240)")
    p.add_argument("--seed", type=int, default=0, help="seed of the viewpoint order (default 0)")
    p.add_argument("--run", action=PathArg, default=None,
                   help="a run whose generated tools (RUN/assets/tools, [tool_family]) may be named")
    p.add_argument("--rerun", action=PathArg, default=None, metavar="FILE.rrd",
                   help="also write the views and their descriptors as a Rerun recording")
    p.add_argument("--quiet", action="store_true", help="no progress bar")

    p = add_command(sub, "describe", _cmd_describe)
    p.add_argument("images", nargs="+", action=PathArg, metavar="IMAGE")
    p.add_argument("--threshold", type=int, default=20, help="foreground if brighter (default 20)")
    p.add_argument("--smooth", type=int, default=5, help="median filter size in px, 0 = off (default 5)")
