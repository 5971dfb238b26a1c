"""The ``icub-aff-sim`` command: one subcommand per stage.

Every IcubAffSimError becomes one line on stderr and exit status 2; a run whose
work partly failed (some views could not be rendered) exits 3 after writing the rest.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .. import __version__
from ..config import MAX_WORKERS
from ..core.errors import ConfigError, IcubAffSimError, Interrupted
from ..core.names import DESCRIPTORS, MANIPULATORS, OBJECTS, SHAPES

EXIT_ERROR = 2
EXIT_PARTIAL = 3
#: --workers by default: every CPU, within the bound of config.MAX_WORKERS
DEFAULT_WORKERS = min(MAX_WORKERS, max(1, os.cpu_count() or 1))


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 320x240, got {text!r}") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise argparse.ArgumentTypeError(f"image size must be within 16..4096 px, got {text}")
    return w, h


class _PathArg(argparse.Action):
    """Stores a path argument as a Path; a blank one is noted and refused by main() in
    one line, before any work: Path("") is ".", the current folder, which a run or an
    output would then be written into."""

    def __call__(self, parser, namespace, values, option_string=None):
        given = values if isinstance(values, list) else [values]
        if any(isinstance(v, str) and not v.strip() for v in given) and not hasattr(namespace, "blank_path"):
            namespace.blank_path = option_string or self.metavar or self.dest.upper()
        paths = [v if v is None else Path(v) for v in given]
        setattr(namespace, self.dest, paths if isinstance(values, list) else paths[0])


def _refuse_blank_path(args: argparse.Namespace) -> None:
    flag = getattr(args, "blank_path", None)
    if flag is not None:
        raise ConfigError(f"{flag} is empty: give a path (an empty one would mean the current "
                          "folder)")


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
    DIR/<shape>/NNN.png, DIR/views.parquet, DIR/views.csv and DIR/contact_sheet.png.

    example: icub-aff-sim imagine straight arched bent stick rake hook pear ylego lemon
    wball --out runs/imagination
    """
    from ..config import MAX_SEED
    from ..models.catalog import ToolCatalog
    from ..storage.rundir import check_output_dir
    from ..vision.imagination import check_views, imagine, write_imagination

    check_views(args.views)
    if not 0 <= args.seed <= MAX_SEED:
        raise ConfigError(f"--seed must be within 0..{MAX_SEED} (64 bits), got {args.seed}")
    check_output_dir(args.out)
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
    for shape, view, reason in summary.failures:
        print(f"  failed view {shape}/{view:03d}: {reason}", file=sys.stderr)
    if summary.failures:
        print(f"  (listed in {args.out}/view_errors.csv)", file=sys.stderr)
        return EXIT_PARTIAL
    return 0


def _require_tools(path: Path) -> None:
    """imagine --run: a run whose generated tools can be named (else it would be ignored)."""
    run = _run(path, "--run")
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


def _check_counts(args: argparse.Namespace) -> None:
    """--workers and --limit, checked before a run's folder or lock is created."""
    from ..config import check_limit, check_workers

    check_workers(args.workers)
    check_limit(getattr(args, "limit", None))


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
    _check_counts(args)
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
    _check_counts(args)  # and every option's, before the lock file is made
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


def _run(path: Path, flag: str = ""):
    """The RunDir at ``path``, refused in one line if it is not a run (manifest checked);
    ``flag`` names the option that gave it."""
    from ..storage.rundir import RunDir

    return RunDir(path).require_run(flag)


def _cmd_plot_effects(args: argparse.Namespace) -> int:
    """Draw the effects of a run, one panel per manipulator (the paper's Figure 3).

    Scatter of every ok trial's effect (dx, dy) [m], one panel per manipulator, coloured
    by action, seen from above with the robot at the bottom.

    example: icub-aff-sim plot-effects runs/paper
    """

    from ..analysis.figures import effects_figure
    from ..storage.rundir import check_output_file
    from ..storage.schema import ok_trials

    run = _run(args.run)
    out = args.out or run.writable(run.effects_figure)
    check_output_file(out)
    trials = run.trials()
    ok = ok_trials(trials).to_pylist()
    if not ok:
        raise ConfigError(f"{args.run} has no ok trial to plot")
    paths = None
    if args.paths:
        from ..storage.schema import read_trajectories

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

    example: icub-aff-sim fidelity runs/paper --views runs/paper
    """
    from ..analysis.fidelity import fidelity, format_fidelity

    if args.run is None and args.views is None:
        raise ConfigError("give a run directory, --views RUN_OR_VIEWS_DIR, or both")
    if args.real_views is not None and args.views is None:
        raise ConfigError("--real-views compares the hands of --views: give --views too")
    for path, flag in ((args.views, "--views"), (args.real_views, "--real-views")):
        if path is not None:
            _views_table_in(path, flag)  # every input checked before anything is printed
    run = None if args.run is None else _run(args.run)
    if run is not None:
        print(format_fidelity(fidelity(run.trials()), include_missing=args.all))
    if args.views is not None:
        if args.run is not None:
            print()
        print(_view_fidelity_text(args.views))
    if args.real_views is not None:
        print()
        print(_hand_distances_text(args.views, args.real_views))
    return 0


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


# --- learning: published data, evaluation, queries, regression (issue 4) --------------

def _cmd_import_published(args: argparse.Namespace) -> int:
    """Import the published real-iCub dataset folder into a run directory.

    Read the published hand-posture dataset (cont_desc_noheader.txt,
    cont_eff_noheader.txt and, when present, tool_cont_desc_noheader.txt,
    tool_cont_eff_noheader.txt) into RUN: trials/part-published.parquet,
    views/views.parquet and manifest.json, so evaluate, predict, select and regress work
    on the real robot's data. A malformed line is refused with file:line; an OUT that
    holds another run is refused.

    example: icub-aff-sim import-published ~/hand-posture-affordances --out runs/real
    """
    from ..storage.published import import_published

    s = import_published(args.dir, args.out)
    views = ", ".join(f"{k} {v}" for k, v in s.views.items())
    print(f"imported {s.hand_trials} hand trials and {s.tool_trials} tool trials from {args.dir} "
          f"into {args.out}; views: {views}")
    for note in s.notes:
        print(f"  note: {note}")
    return 0


def _cmd_export_published(args: argparse.Namespace) -> int:
    """Write a run in the published plain-text format (for the original MATLAB code).

    Write the run's ok trials and views as cont_desc_noheader.txt,
    cont_eff_noheader.txt, tool_cont_desc_noheader.txt and tool_cont_eff_noheader.txt
    (ids of the published dataset; u, v pixel columns written as 0, since runs do not
    record them; shapes without a published id left out and listed).

    example: icub-aff-sim export-published runs/paper --out runs/paper/published
    """
    from ..storage.published import export_published

    run = _run(args.run)
    out = args.out or run.published_dir
    own = out.resolve() == run.published_dir.resolve()
    s = export_published(run, out, overwrite=args.force or own)
    print(f"exported {s.hand_trials} hand trials and {s.tool_trials} tool trials of {args.run} "
          f"to {', '.join(str(f) for f in s.files)} (u, v pixel columns written as 0)")
    for note in s.notes:
        print(f"  note: {note}")
    return 0


def _noise(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a noise half-width in metres, got {text!r}") from None
    if not (0.0 <= value < 1.0):
        raise argparse.ArgumentTypeError(f"noise must be within [0, 1) m, got {text}")
    return value


#: The flag of each learning setting a command-line option overrides.
_LEARNING_FLAGS = {"hand_effect_noise": "--hand-noise", "tool_effect_noise": "--tool-noise",
                   "seed": "--seed", "train_fraction": "--train-fraction"}


def _overrides(args: argparse.Namespace) -> dict:
    """The learning settings the data options (_add_data_options) override (None: not),
    each validated in one line naming its flag before the command touches the run."""
    from ..config import learning_value

    given = {"hand_effect_noise": args.hand_noise, "tool_effect_noise": args.tool_noise,
             "seed": args.seed}
    for key, value in given.items():
        if value is not None:
            learning_value(_LEARNING_FLAGS[key], key, value)
    return given


def _print_result(args: argparse.Namespace, result: dict, text, path: Path) -> int:
    """Print a command's result (as JSON with --json, else as ``text(result)``) and where
    it was written."""
    import json

    if args.json:
        print(json.dumps(result.to_json(), indent=2))
    else:
        print(text(result))
        print(f"\nwrote {path} ({result.seconds:.2f} s)")
    return 0


def _command(sub, name: str, func, run: bool = False, more: str = "") -> argparse.ArgumentParser:
    """Register subcommand ``name`` run by ``func``, documented by the docstring of
    ``func``: its first paragraph is the one-line help, its last (``example: ...``) the
    epilog, the paragraphs between them the description. ``run``: the command's first
    argument is a run directory; ``more``: a last sentence of the description."""
    import inspect

    paragraphs = [" ".join(p.split()) for p in inspect.cleandoc(func.__doc__).split("\n\n")]
    help_line = paragraphs[0].rstrip(".")
    p = sub.add_parser(name, help=help_line[0].lower() + help_line[1:],
                       description=" ".join([*paragraphs[1:-1], more]).strip() or None,
                       epilog=paragraphs[-1])
    if run:
        p.add_argument("run", action=_PathArg, help="run directory")
    p.set_defaults(func=func)
    return p


def _add_data_options(p: argparse.ArgumentParser) -> None:
    # defaults: the run's config.toml [learning] (the paper's values where it has none);
    # a flag given overrides it and metrics.json records the override
    p.add_argument("--hand-noise", type=_noise, default=None, metavar="M",
                   help="uniform noise half-width added to each hand effect of each expanded "
                   "row [m] (default: the run's [learning] hand_effect_noise, else 0.02 as in "
                   "the paper)")
    p.add_argument("--tool-noise", type=_noise, default=None, metavar="M",
                   help="the same for tool rows [m] (default: the run's [learning] "
                   "tool_effect_noise, else 0, as in the paper)")
    p.add_argument("--seed", type=int, default=None,
                   help="seed of the noise and split (default: the run's [learning] seed, else 0)")


def _cmd_evaluate(args: argparse.Namespace) -> int:
    """Train the affordance networks and measure accuracy and tool selection.

    The three experiments of the 2017 paper on RUN: 80% hand / 20% hand, 80% tool / 20%
    tool (seeded random splits of the expanded rows) and 100% hand / 100% tool; accuracy
    per axis (the paper's measure) and both axes at once; tool selection by the
    hand-trained (HT) and tool-trained (TT) networks, strict and generous criteria;
    printed beside the paper's numbers. Writes RUN/report/metrics.json,
    RUN/affordances.parquet and RUN/models/*.json (reused while their inputs are
    unchanged). Experiments the run lacks data for are reported as not available.

    example: icub-aff-sim evaluate runs/real --json
    """

    from ..analysis.report import metrics_text, write_metrics
    from ..config import learning_value
    from ..learning.experiments import evaluate_run
    from ..learning.settings import resolve_settings

    overrides = _overrides(args)
    if args.train_fraction is not None:
        learning_value("--train-fraction", "train_fraction", args.train_fraction)
    run = _run(args.run)
    # the settings checked before the lock: a bad value leaves nothing behind
    resolve_settings(run, train_fraction=args.train_fraction, **overrides)
    with run.lock("evaluate"):  # it writes models/, affordances.parquet and metrics.json
        metrics = evaluate_run(run, train_fraction=args.train_fraction, **overrides)
        path = write_metrics(run, metrics)
    return _print_result(args, metrics, metrics_text, path)


def _query_network(args: argparse.Namespace):
    from ..learning.cache import trained_network
    from ..learning.rows import choose_training, learning_data
    from ..learning.settings import resolve_settings
    from ..storage.rundir import check_output_dir

    overrides = _overrides(args)  # the options' values first, then the run
    run = _run(args.run)
    cfg = resolve_settings(run, **overrides).config
    models = run.writable(run.models_dir)  # never probed through a link
    try:  # a run on a read-only share still answers, without keeping its caches
        check_output_dir(models)
        cache = True
    except ConfigError:
        cache = False
    data = learning_data(run, cfg, write_cache=cache)
    kind = choose_training(data, args.train)
    name = f"{kind}_100"
    return data, name, trained_network(run, name, getattr(data, kind), cfg.network_args(),
                                       save=cache)


def _cmd_predict(args: argparse.Namespace) -> int:
    """Print the 5x5 effect posterior of a manipulator, object and action.

    p(EffectX, EffectY | manipulator, object, action), averaged over every (manipulator
    view x object view) pair of the run, with the effect bin edges [m].

    example: icub-aff-sim predict runs/real --manipulator rake --object pear --action draw
    """
    import json

    import numpy as np

    from ..core.names import Action, object_kind
    from ..learning.metrics import average_posterior, bin_labels
    from ..learning.rows import query_views
    from ..models.catalog import ToolCatalog

    action = Action.parse(args.action).label
    # unknown names (the run's generated tools are known): before any work
    ToolCatalog.of_run(args.run).manipulator(args.manipulator), object_kind(args.object)
    data, name, net = _query_network(args)
    mv, ov = query_views(data, args.manipulator, args.object)
    p, seen = average_posterior(net, mv, ov, action)
    px, py = p.sum(axis=1), p.sum(axis=0)
    labels = bin_labels(net.effect_edges)
    if args.json:
        print(json.dumps({
            "manipulator": args.manipulator, "object": args.object, "action": action,
            "network": f"models/{name}.json", "effect_edges": list(net.effect_edges),
            "posterior": p.tolist(), "p_effect_x": px.tolist(), "p_effect_y": py.tolist(),
            "bins": [int(px.argmax()), int(py.argmax())], "views": [len(mv), len(ov)],
            "seen_fraction": seen}, indent=2))
        return 0
    print(f"p(EffectX, EffectY | {args.manipulator}, {args.object}, {action}) [m], network "
          f"{name} ({net.training_rows} training rows), averaged over {len(mv)} x {len(ov)} "
          f"view pairs ({100 * seen:.0f}% of them in parent configurations seen in training)")
    print("EffectX = dx (+ toward the robot), EffectY = dy (+ to the robot's right)\n")
    w = max(len(s) for s in labels) + 2
    print("EffectX \\ EffectY".ljust(w) + "".join(s.rjust(w) for s in labels) + "p(EffectX)".rjust(w))
    for i, label in enumerate(labels):
        print(label.ljust(w) + "".join(f"{v:.3f}".rjust(w) for v in p[i]) + f"{px[i]:.3f}".rjust(w))
    print("p(EffectY)".ljust(w) + "".join(f"{v:.3f}".rjust(w) for v in py))
    bx, by = int(np.argmax(px)), int(np.argmax(py))
    print(f"\nmost likely: EffectX {labels[bx]} (p {px[bx]:.2f}), EffectY {labels[by]} "
          f"(p {py[by]:.2f})")
    return 0


def _cmd_select(args: argparse.Namespace) -> int:
    """Rank the tools for an action by their selection score.

    For each tool, the fraction of (tool view x object view) queries whose posterior
    meets the action's criterion (strict: two bins vs three; generous: two vs two);
    tools ranked by the strict score. By default over every object's views. A run with a
    tool family ranks its generated tools too.

    example: icub-aff-sim select runs/real --action draw --object pear
    """
    from ..core.names import Action, object_kind
    from ..learning.metrics import selection_scores
    from ..learning.rows import manipulator_views, object_views

    action = Action.parse(args.action).label
    if args.object is not None:
        object_kind(args.object)
    data, name, net = _query_network(args)
    tools = {**manipulator_views(data.views, "tool"), **manipulator_views(data.views, "family", data.catalog)}
    objects = object_views(data.views, "tool", only=args.object)
    if not tools:
        raise ConfigError(f"{args.run} has no tool views to select among")
    if not objects:
        raise ConfigError(f"{args.run} has no views of {args.object or 'any object'}")
    strict = selection_scores(net, tools, objects, (action,), "strict")[action]
    generous = selection_scores(net, tools, objects, (action,), "generous")[action]
    ranked = sorted(tools, key=lambda t: (-strict[t], -generous[t], t))
    print(f"tools for {action}, network {name} ({net.training_rows} training rows), over every "
          f"(tool view x object view) of {', '.join(objects)}: the fraction of queries whose "
          "posterior promises the effect")
    w = max(8, *(len(t) + 2 for t in ranked))
    print(f"{'rank':<6}{'tool':<{w}}{'strict (2 vs 3)':>17}{'generous (2 vs 2)':>19}")
    for i, t in enumerate(ranked, start=1):
        print(f"{i:<6}{t:<{w}}{strict[t]:>17.2f}{generous[t]:>19.2f}")
    return 0


def _cmd_regress(args: argparse.Namespace) -> int:
    """Compare predicted effect bins and the effects behind them with a golden file.

    Predict the effect bins and view-averaged posteriors of every manipulator x object
    of the run's trials x every action, with the networks trained on all hand rows and
    on all tool rows, summarise each cell's effects and keep each trial's, and compare
    them with FILE. Trials that differ from the golden run's by numerical noise only
    (another CPU's kernels, a 1e-9 m nudge: contacts amplify it) are told from a
    simulator change by pairing each trial with its golden one: noise moves trials in no
    preferred direction, and moves few of the trials the golden file's noise probe found
    stable; predictions that moved within that noise are listed but not counted. Exit
    status 1 if anything changed. --tolerance compares the predictions strictly,
    whatever the trials. --update rewrites FILE instead, with its noise probe (a campaign
    run's ok trials simulated once more with the object nudged by 1e-9 m).

    example: icub-aff-sim regress runs/paper --golden tests/data/paper_golden.json
    """
    from ..learning.golden import compare_golden, read_golden, regression_predictions, write_golden
    from ..storage.rundir import check_output_file

    if args.tolerance is not None and not 0 <= args.tolerance <= 1:  # NaN fails too
        raise ConfigError(f"--tolerance must be within [0, 1] (a change of a probability), "
                          f"got {args.tolerance}")
    _check_counts(args)
    overrides = _overrides(args)  # before the noise probe's minutes of work
    run = _run(args.run)
    if args.update:
        check_output_file(args.golden, "--golden")
    golden = None if args.update else read_golden(args.golden)
    probe = None
    if args.update:
        from ..core.progress import Progress
        from ..pipeline.noise_probe import noise_probe

        bar: list[Progress] = []

        def advance(done: int, total: int) -> None:  # "regress: noise probe 120/475 ..."
            if not bar:
                bar.append(Progress(total, "regress: noise probe", unit="trial"))
            bar[0].update(done - bar[0].done)

        probe = noise_probe(run, args.workers, progress=advance)
        if bar:
            bar[0].close()
    current = regression_predictions(run, probe=probe, **overrides)
    n = len(current["predictions"])
    if args.update:
        write_golden(args.golden, current)
        stable = "" if probe is None else (
            f"; noise probe: {sum(v < 1e-9 for v in probe.values())} of {len(probe)} trials "
            "do not amplify numerical noise")
        print(f"wrote {args.golden}: {n} predictions, {len(current['effects'])} cells' "
              f"effects{stable}")
        return 0
    report = compare_golden(current, golden, args.tolerance)
    mode = "strict" if args.tolerance is not None else "noise-aware"
    if report.changes:
        print(f"{len(report.changes)} changes against {args.golden} ({mode}):")
        for c in report.changes:
            print(f"  {c}")
        return 1
    if report.noise:
        print(f"no change against {args.golden}: {report.noise[0]}")
        for c in report.noise[1:]:
            print(f"  noise: {c}")
        return 0
    print(f"all {n} predictions match {args.golden} ({mode}"
          f"{', trials identical' if report.trials_identical else ''})")
    return 0


def _add_learning_commands(sub) -> None:
    from ..core.names import ACTION_NAMES

    p = _command(sub, "import-published", _cmd_import_published)
    p.add_argument("dir", action=_PathArg, metavar="DIR", help="the published dataset folder")
    p.add_argument("--out", action=_PathArg, required=True, help="run directory to write")

    p = _command(sub, "export-published", _cmd_export_published, run=True)
    p.add_argument("--out", action=_PathArg, default=None, help="folder (default RUN/published)")
    p.add_argument("--force", action="store_true", help="overwrite published files in --out")

    p = _command(sub, "evaluate", _cmd_evaluate, run=True)
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")
    p.add_argument("--train-fraction", type=float, default=None,
                   help="training share of the 80/20 experiments (default: the run's "
                   "[learning] train_fraction, else 0.8)")
    _add_data_options(p)

    train_help = ("rows the network is trained on: hand, tool, or auto = hand if the run "
                  "has hand trials, else tool (default auto)")
    p = _command(sub, "predict", _cmd_predict, run=True)
    p.add_argument("--manipulator", required=True, help=f"one of {', '.join(MANIPULATORS)}")
    p.add_argument("--object", required=True, help=f"one of {', '.join(OBJECTS)}")
    p.add_argument("--action", required=True, help=f"one of {', '.join(ACTION_NAMES)}")
    p.add_argument("--train", default="auto", choices=("auto", "hand", "tool"), help=train_help)
    p.add_argument("--json", action="store_true", help="print the answer as JSON")
    _add_data_options(p)

    p = _command(sub, "select", _cmd_select, run=True)
    p.add_argument("--action", required=True, help=f"one of {', '.join(ACTION_NAMES)}")
    p.add_argument("--object", default=None, help="only this object's views (default: all)")
    p.add_argument("--train", default="auto", choices=("auto", "hand", "tool"), help=train_help)
    _add_data_options(p)

    p = _command(sub, "regress", _cmd_regress, run=True)
    p.add_argument("--golden", action=_PathArg, required=True, metavar="FILE", help="golden JSON file")
    p.add_argument("--update", action="store_true", help="rewrite the golden file")
    p.add_argument("--workers", type=int, default=DEFAULT_WORKERS,
                   help="with --update: worker processes of the noise probe (default: all CPUs, at most 64)")
    p.add_argument("--tolerance", type=float, default=None,
                   help="compare the predictions strictly: the largest accepted change of a "
                   "posterior probability (e.g. 1e-6); without it, predictions that moved "
                   "only because the trials differ by numerical noise are not counted")
    _add_data_options(p)


# --- transfer: from one run to another, simulation to the real robot (issue 8) --------

def _cmd_transfer(args: argparse.Namespace) -> int:
    """Train on one run, test on another (a simulated run on the real robot's data).

    Train the affordance networks on RUN_A's hand rows (and tool rows when it has them)
    and test them on RUN_B's hand and tool rows, each run with its own views: per pair
    (hand->hand, hand->tool, tool->hand, tool->tool) the accuracy per axis and both
    axes, the action-only baseline trained on the same rows, and B's own figure (trained
    on B) for comparison; every action's tool selection of A's hand-trained network on
    B's tool and object views beside B's measured success. Writes
    RUN_A/report/transfer-<name of B>.json and caches the networks in RUN_A/models;
    RUN_B is only read.

    example: icub-aff-sim transfer --train runs/paper --test runs/real --json
    """

    from ..analysis.report import transfer_text
    from ..core.io import atomic_write_json
    from ..learning.transfer import transfer_path, transfer_runs
    from ..storage.rundir import RunDir, check_output_dir, check_output_file

    overrides = _overrides(args)  # the options' values first, then the runs
    train, test = _run(args.train, "--train"), _run(args.test, "--test")
    path = transfer_path(args.train, args.test)
    if RunDir(args.train).is_run():  # it keeps the result and the networks: checked first
        check_output_file(path, "--train")
        check_output_dir(RunDir(args.train).models_dir, "--train")
    result = transfer_runs(train, test, **overrides)
    atomic_write_json(path, result.to_json())
    return _print_result(args, result, transfer_text, path)


def _add_transfer_command(sub) -> None:
    p = _command(sub, "transfer", _cmd_transfer)
    p.add_argument("--train", action=_PathArg, required=True, metavar="RUN_A", help="run to train on")
    p.add_argument("--test", action=_PathArg, required=True, metavar="RUN_B", help="run to test on "
                   "(an imported published dataset, say: icub-aff-sim import-published)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    _add_data_options(p)


# --- looking at a trial: replay and the viewer (issue 11) ------------------------------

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
    from ..pipeline.replay import check_video_path, replay_trial, run_config, stored_trial
    from ..storage.rundir import check_output_file

    run = _run(args.run)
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


def _cmd_numerics(args: argparse.Namespace) -> int:
    """Show the numeric kernels trials are computed with here, or the variables that pin them.

    Trials are the same bit for bit on every x86-64 CPU when OpenBLAS runs its Sandybridge
    kernels on one thread, glibc's libm its plain (not FMA) variants and NumPy its
    baseline loops. The command line pins them by itself; a Python program that runs
    trials must be started with the variables --env prints (they act when a process
    starts). Exit status 1 when this process is not pinned (beyond x86-64: always).

    example: eval "$(icub-aff-sim numerics --env)" && python my_campaign.py
    """
    import json
    import shlex

    from ..core.numerics import pinned_variables, status, unpinned_note

    if args.env:
        for key, value in pinned_variables().items():
            print(f"export {key}={shlex.quote(value)}")
        return 0
    s = status()
    if args.json:
        print(json.dumps({**s.as_dict(), "identity": s.identity()}, indent=2))
    else:
        print(f"machine {s.machine}, {s.libc}")
        print(f"BLAS: {'; '.join(s.blas) or 'none found'}")
        print(f"NumPy dispatch above its baseline: {' '.join(s.numpy_dispatch) or 'none'}")
        print(f"libm: {s.libm} variants")
        print(f"pinned: {'yes' if s.pinned else 'no'} ({s.identity()})")
        note = unpinned_note()
        if note:
            print(note)
    return 0 if s.pinned else 1


def _add_replay_commands(sub) -> None:
    p = _command(sub, "replay", _cmd_replay, run=True)
    p.add_argument("trial_id", metavar="TRIAL_ID", help="e.g. rake-pear-draw-000")
    p.add_argument("--out", action=_PathArg, default=None,
                   help="FILE.mp4 or FILE.gif (default ./TRIAL_ID.mp4)")
    p.add_argument("--camera", default="side", help="side (default), eye or a scene camera name")
    p.add_argument("--size", type=_size, default=(320, 240), help="frame size WxH (default 320x240)")
    p.add_argument("--fps", type=_fps, default=25.0,
                   help="frames per simulated second, at most 25 (default 25: real time)")
    p.add_argument("--no-overlay", action="store_true",
                   help="no text (trial, phase, time) and no object path")

    p = _command(sub, "view", _cmd_view)
    p.add_argument("--manipulator", required=True, help=f"one of {', '.join(MANIPULATORS)}")
    p.add_argument("--object", default=None, help=f"one of {', '.join(OBJECTS)} (default none)")
    p.add_argument("--seconds", type=float, default=None,
                   help="close the viewer after this long (default: when its window closes)")


class _Parser(argparse.ArgumentParser):
    """An argument error is one line, as every other bad input: what is wrong and where
    the usage is (argparse would print the whole usage block first)."""

    commands = None  # the root's subcommands: an unknown option is the command's error

    def error(self, message: str):
        self.exit(EXIT_ERROR, f"{self.prog}: error: {message} (see {self.prog} --help)\n")

    def parse_args(self, args=None, namespace=None):
        ns, extra = self.parse_known_args(args, namespace)
        if extra:
            command = self.commands.choices.get(getattr(ns, "command", None)) if self.commands else None
            (command or self).error(f"unrecognized arguments: {' '.join(extra)}")
        return ns


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="icub-aff-sim",
        description="A MuJoCo testbed regenerating the iCub hand-to-tool affordance experiment "
        "(Saponaro et al., ICDL-EpiRob 2017): simulated iCub, imagination of silhouettes, "
        "shape descriptors.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                parser_class=_Parser)
    parser.commands = sub

    p = _command(sub, "imagine", _cmd_imagine, more=f"Shapes: {', '.join(SHAPES)}.")
    p.add_argument("shapes", nargs="+", metavar="SHAPE", help="manipulator or object names")
    p.add_argument("--views", type=_views, default="published",
                   help="viewpoints per shape, or 'published' (default): the published arm "
                   "perturbations of each hand posture (15, 15, 13), 12-13 per tool and object")
    p.add_argument("--out", action=_PathArg, required=True, help="output folder")
    p.add_argument("--size", type=_size, default=(320, 240), help="image size WxH (default 320x240)")
    p.add_argument("--seed", type=int, default=0, help="seed of the viewpoint order (default 0)")
    p.add_argument("--run", action=_PathArg, default=None,
                   help="a run whose generated tools (RUN/assets/tools, [tool_family]) may be named")
    p.add_argument("--quiet", action="store_true", help="no progress bar")

    p = _command(sub, "describe", _cmd_describe)
    p.add_argument("images", nargs="+", action=_PathArg, metavar="IMAGE")
    p.add_argument("--threshold", type=int, default=20, help="foreground if brighter (default 20)")
    p.add_argument("--smooth", type=int, default=5, help="median filter size in px, 0 = off (default 5)")

    p = _command(sub, "collect", _cmd_collect)
    p.add_argument("--config", action=_PathArg, required=True, help="experiment config (TOML)")
    p.add_argument("--out", action=_PathArg, required=True, help="run directory")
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

    p = _command(sub, "plot-effects", _cmd_plot_effects, run=True)
    p.add_argument("--out", action=_PathArg, default=None, help="PNG path (default RUN/report/effects.png)")
    p.add_argument("--paths", action="store_true",
                   help="draw each trial's object path from RUN/trajectories (collect --record)")

    p = _command(sub, "fidelity", _cmd_fidelity)
    p.add_argument("run", action=_PathArg, nargs="?", default=None, help="run directory")
    p.add_argument("--all", action="store_true", help="also list real cells the run has no trial for")
    views_help = {
        "--views": "also (or only) compare the views' descriptor means with the published means "
        "and spreads: distance in published sd; within tolerance: hands within 0.05, tools "
        "and objects within 1 sd",
        "--real-views": "with --views: also compare its hand postures with these (e.g. an "
        "imported real run) in all 12 descriptors the network reads, in the real hand views' "
        "pooled sd"}
    for flag, text in views_help.items():
        p.add_argument(flag, action=_PathArg, default=None, metavar="RUN_OR_VIEWS_DIR", help=text)

    p = _command(sub, "reproduce", _cmd_reproduce)
    p.add_argument("--config", action=_PathArg, default=Path("experiments/paper.toml"),
                   help="experiment config (default experiments/paper.toml)")
    p.add_argument("--out", action=_PathArg, required=True, help="run directory")
    p.add_argument("--workers", type=int, default=DEFAULT_WORKERS,
                   help="worker processes for the campaign (default: all CPUs, at most 64)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("--real", action=_PathArg, default=None, metavar="PATH",
                   help="the real robot's data (a published-format folder, imported into "
                   "OUT/real, or an imported run): adds the transfer from this simulated run to "
                   "it, section 'From simulation to the real robot' of report.md")

    _add_learning_commands(sub)
    _add_transfer_command(sub)
    _add_replay_commands(sub)
    p = _command(sub, "numerics", _cmd_numerics)
    p.add_argument("--env", action="store_true",
                   help="print the pinned variables as shell export lines")
    p.add_argument("--json", action="store_true", help="print the measured state as JSON")
    return parser


#: Commands that simulate trials or render views: told when this process's numerics are
#: not the pinned ones (beyond x86-64, or ICUB_AFF_SIM_NUMERICS=native).
SIMULATING = ("collect", "reproduce", "replay", "imagine", "regress")


def _note_numerics(command: str) -> None:
    """One line on stderr when trials here may differ from other machines' in the last
    bits; the workers of this run inherit the flag that keeps them quiet."""
    from ..core.numerics import take_note

    note = take_note()
    if note:
        print(f"icub-aff-sim {command}: {note}", file=sys.stderr)


#: MUJOCO_GL values both MuJoCo and dm_control accept (synonyms of egl, glfw, osmesa and
#: of no rendering); either library raises at import on any other.
MUJOCO_GL_VALUES = ("egl", "glfw", "osmesa", "", "on", "enable", "enabled", "true", "1",
                    "off", "disable", "disabled", "false", "0")


def _check_mujoco_gl() -> None:
    value = os.environ.get("MUJOCO_GL")
    if value is not None and value not in MUJOCO_GL_VALUES:
        raise ConfigError(f"MUJOCO_GL={value!r} is not a rendering backend: set it to egl "
                          "(headless, the default), glfw (a display) or osmesa (software "
                          "rendering), or unset it")


def main(argv: list[str] | None = None) -> int:
    """The command line; run as a program (``argv`` None) it first makes sure its process
    computes with the pinned numeric kernels (numerics.reexec_pinned), so its trials are
    the same on every x86-64 CPU. Ctrl-C, SIGTERM and SIGHUP end every command with one
    line and exit status 128 + the signal (signals.py), once it saved what it had."""
    from ..pipeline import signals

    if argv is None:
        signals.block()  # until handled below: a stop while executing again is not lost
        from ..core.numerics import reexec_pinned

        reexec_pinned()
    parser = build_parser()
    args = parser.parse_args(argv)
    with signals.handling(ignore_after=argv is None):
        try:
            signals.check()  # a signal held since the start
            _refuse_blank_path(args)
            _check_mujoco_gl()
            if args.command in SIMULATING:
                _note_numerics(args.command)
            return args.func(args)
        except BaseException as exc:
            with signals.shielded(raise_pending=False):  # stopping: a second signal waits
                return _exit(args, exc)


def _exit(args: argparse.Namespace, exc: BaseException) -> int:
    """The exit status for ``exc``, after its one line on stderr (re-raised when it is
    neither the package's error nor a stop: a bug, whose traceback is wanted)."""
    from ..pipeline import signals

    command = args.command
    if isinstance(exc, Interrupted):  # saved what it had: say so, and how to resume
        print(f"icub-aff-sim {command}: {exc}", file=sys.stderr)
        return exc.exit_status
    signum = signals.signal_of(exc)
    if signum is not None:  # stopped outside the work that says what it saved
        print(f"icub-aff-sim {command}: {_stopped(args, signum)}", file=sys.stderr)
        return 128 + signum
    if isinstance(exc, IcubAffSimError):
        print(f"icub-aff-sim {command}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    if isinstance(exc, OSError):  # a file operation the system refused where none was expected
        from ..core.io import describe_os_error

        print(f"icub-aff-sim {command}: error: {describe_os_error(exc)}", file=sys.stderr)
        return EXIT_ERROR
    raise exc


def _stopped(args: argparse.Namespace, signum: int) -> str:
    """The line of a stop outside a campaign's own handling (the config read, the lock,
    the simulator's imports, the summary printed): for collect and reproduce the
    campaign's line (how many trials RUN holds), for the others the signal."""
    from ..pipeline import signals

    if args.command in ("collect", "reproduce"):
        try:
            from ..config import load_config
            from ..pipeline.campaign import interrupted  # imported again if the stop cut its import
            from ..storage.rundir import RunDir

            return str(interrupted(signum, load_config(args.config), RunDir(args.out)))
        except Exception:  # noqa: BLE001 (a bad config or OUT: said by the rerun)
            pass
    return (f"interrupted by {signals.name(signum)}; what it finished is saved: run the "
            "same command again to resume")


__all__ = ["main", "build_parser", "MANIPULATORS", "OBJECTS"]

