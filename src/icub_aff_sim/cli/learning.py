"""The commands of the affordance networks: evaluate, predict, select, regress and
transfer, and the learning settings their options override."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..core.errors import ConfigError
from ..core.names import MANIPULATORS, OBJECTS
from .options import DEFAULT_WORKERS, PathArg, add_command, check_counts, require_run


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
    run = require_run(args.run)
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
    run = require_run(args.run)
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
    check_counts(args)
    overrides = _overrides(args)  # before the noise probe's minutes of work
    run = require_run(args.run)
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
    train, test = require_run(args.train, "--train"), require_run(args.test, "--test")
    path = transfer_path(args.train, args.test)
    if RunDir(args.train).is_run():  # it keeps the result and the networks: checked first
        check_output_file(path, "--train")
        check_output_dir(RunDir(args.train).models_dir, "--train")
    result = transfer_runs(train, test, **overrides)
    atomic_write_json(path, result.to_json())
    return _print_result(args, result, transfer_text, path)


def add_parsers(sub) -> None:
    from ..core.names import ACTION_NAMES

    p = add_command(sub, "evaluate", _cmd_evaluate, run=True)
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")
    p.add_argument("--train-fraction", type=float, default=None,
                   help="training share of the 80/20 experiments (default: the run's "
                   "[learning] train_fraction, else 0.8)")
    _add_data_options(p)

    train_help = ("rows the network is trained on: hand, tool, or auto = hand if the run "
                  "has hand trials, else tool (default auto)")
    p = add_command(sub, "predict", _cmd_predict, run=True)
    p.add_argument("--manipulator", required=True, help=f"one of {', '.join(MANIPULATORS)}")
    p.add_argument("--object", required=True, help=f"one of {', '.join(OBJECTS)}")
    p.add_argument("--action", required=True, help=f"one of {', '.join(ACTION_NAMES)}")
    p.add_argument("--train", default="auto", choices=("auto", "hand", "tool"), help=train_help)
    p.add_argument("--json", action="store_true", help="print the answer as JSON")
    _add_data_options(p)

    p = add_command(sub, "select", _cmd_select, run=True)
    p.add_argument("--action", required=True, help=f"one of {', '.join(ACTION_NAMES)}")
    p.add_argument("--object", default=None, help="only this object's views (default: all)")
    p.add_argument("--train", default="auto", choices=("auto", "hand", "tool"), help=train_help)
    _add_data_options(p)

    p = add_command(sub, "regress", _cmd_regress, run=True)
    p.add_argument("--golden", action=PathArg, required=True, metavar="FILE", help="golden JSON file")
    p.add_argument("--update", action="store_true", help="rewrite the golden file")
    p.add_argument("--workers", type=int, default=DEFAULT_WORKERS,
                   help="with --update: worker processes of the noise probe (default: all CPUs, at most 64)")
    p.add_argument("--tolerance", type=float, default=None,
                   help="compare the predictions strictly: the largest accepted change of a "
                   "posterior probability (e.g. 1e-6); without it, predictions that moved "
                   "only because the trials differ by numerical noise are not counted")
    _add_data_options(p)

    p = add_command(sub, "transfer", _cmd_transfer)
    p.add_argument("--train", action=PathArg, required=True, metavar="RUN_A", help="run to train on")
    p.add_argument("--test", action=PathArg, required=True, metavar="RUN_B", help="run to test on "
                   "(an imported published dataset, say: icub-aff-sim import-published)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    _add_data_options(p)
