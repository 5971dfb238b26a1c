"""The run-level learning stage: affordance rows and trained networks cached in a run.

Reads a run directory through dataset.py, caches the affordance table
(RUN/affordances.parquet) and the trained networks (RUN/models/*.json) and reuses them
while their inputs are unchanged; evaluates a run (the paper's three experiments, the
action-only baselines, tool selection, measured success) and transfers what one run
teaches to another (a simulated run to the real robot's, say). The metrics themselves
are evaluation.py's.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa

from .. import __version__
from ..config import LearningConfig, load_config, parse_learning
from ..core.errors import ConfigError, DatasetError, ModelError
from ..core.names import MANIPULATORS, OBJECTS, POSTURES, TOOLS, Action
from ..models.catalog import ToolCatalog
from ..storage.rundir import RunDir, as_run
from ..storage.schema import ok_trials, read_views
from ..storage.tables import read_affordances, write_affordances
from .expansion import expand_affordances, shape_views
from .metrics import (
    CRITERIA,
    EXPERIMENTS,
    PAPER_ACCURACY,
    PAPER_SELECTION,
    SELECTIONS,
    AffordanceRows,
    accuracy,
    action_only_accuracy,
    benchmark_summary,
    effect_bins,
    measured_success,
    measured_success_counts,
    selection_scores,
    split,
)
from .network import AffordanceNetwork, training_fingerprint

#: The paper's effect noise for hand data [m] (docs/reference.md section 5); tool data had none.
HAND_EFFECT_NOISE = LearningConfig.hand_effect_noise
MIN_ROWS = 10  # fewer expanded rows than this: an experiment is not available
METRICS_FORMAT_VERSION = 1


# --- a run directory ---------------------------------------------------------------

@dataclass
class LearningData:
    """What the learning stage reads from a run: expanded rows per kind and the views."""

    run_dir: Path
    hand: AffordanceRows | None
    tool: AffordanceRows | None
    views: pa.Table
    trial_manipulators: tuple[str, ...]
    trial_objects: tuple[str, ...]
    hand_effect_noise: float
    seed: int
    trials: pa.Table | None = None  # every trial row of the run (ok or not)
    tool_effect_noise: float = 0.0
    catalog: ToolCatalog = ToolCatalog.builtin()  # the run's manipulators


def _digest_columns(h, table: pa.Table, columns) -> None:
    for c in columns:
        col = table.column(c)
        h.update(c.encode())
        if pa.types.is_string(col.type):
            h.update("\x1f".join(map(str, col.to_pylist())).encode())
        else:
            h.update(np.ascontiguousarray(col.to_numpy(zero_copy_only=False)).tobytes())


def _inputs_digest(trials: pa.Table, views: pa.Table) -> str:
    h = hashlib.sha256()
    _digest_columns(h, trials, ("trial_id", "manipulator", "object", "action", "status",
                                "dx", "dy"))
    _digest_columns(h, views, views.column_names)
    return h.hexdigest()


def load_views(run_dir: Path | RunDir) -> pa.Table:
    run = as_run(run_dir)
    path = run.views_table
    if not path.exists():
        raise DatasetError(f"{run.root} has no views table ({path}): render the shapes with "
                           f"`icub-aff-sim imagine ... --out {run.views_dir}`")
    return read_views(path)


def learning_data(run_dir: Path | RunDir, hand_effect_noise: float = HAND_EFFECT_NOISE,
                  seed: int = 0, write_cache: bool = True,
                  tool_effect_noise: float = 0.0) -> LearningData:
    """The run's affordance rows, split by kind. Reuses RUN/affordances.parquet when it
    was made from the same trials, views, noise and seed; otherwise expands the ok trials
    (hand rows with uniform effect noise of half-width ``hand_effect_noise`` [m], tool
    rows with ``tool_effect_noise``, none in the paper) and writes it (unless ``write_cache`` is off: a run
    only read, such as the test run of a transfer, is left as it is)."""
    run = as_run(run_dir).require_run()
    run_dir = run.root
    trials = run.trials()
    views = load_views(run)
    ok = ok_trials(trials)
    if ok.num_rows == 0:
        raise DatasetError(f"{run_dir} has no ok trials (RUN/trials/part-*.parquet)")
    meta_wanted = {
        "format_version": "1",
        "hand_effect_noise": repr(float(hand_effect_noise)),
        "tool_effect_noise": repr(float(tool_effect_noise)),
        "seed": str(int(seed)),
        "inputs": _inputs_digest(trials, views),
    }
    table = None
    if run.affordances.exists():
        try:
            cached, meta = read_affordances(run)
            if all(meta.get(k) == v for k, v in meta_wanted.items()):
                table = cached
        except DatasetError:
            table = None  # unreadable cache: rebuilt below
    catalog = ToolCatalog.of_run(run)
    # a tool family's trials are graded (tool_benchmark), not learned from
    family = set(catalog.family_names)
    fam = np.asarray([m in family for m in ok.column("manipulator").to_pylist()], bool)
    if fam.any():
        ok = ok.filter(pa.array(~fam))
        if ok.num_rows == 0:
            raise DatasetError(f"{run_dir} has no ok trials outside its tool family")
    if table is None:
        kinds = np.asarray([MANIPULATORS[m].kind if m in MANIPULATORS else "?"
                            for m in ok.column("manipulator").to_pylist()], dtype=object)
        unknown = sorted(set(np.asarray(ok.column("manipulator").to_pylist(), dtype=object)
                             [kinds == "?"]))
        if unknown:
            raise DatasetError(f"trials name unknown manipulators {unknown}; known: "
                               f"{', '.join(MANIPULATORS)}")
        hand = expand_affordances(ok.filter(pa.array(kinds == "hand")), views,
                                  effect_noise=hand_effect_noise, seed=seed)
        tool = expand_affordances(ok.filter(pa.array(kinds == "tool")), views,
                                  tool_effect_noise, seed)
        table = pa.concat_tables([hand, tool])
        if write_cache:
            write_affordances(table, run, meta_wanted)
    kinds = np.asarray([MANIPULATORS[m].kind for m in table.column("manipulator").to_pylist()],
                       dtype=object)
    rows = AffordanceRows.from_table(table)
    hand_idx, tool_idx = np.flatnonzero(kinds == "hand"), np.flatnonzero(kinds == "tool")
    return LearningData(
        run_dir,
        rows.subset(hand_idx) if len(hand_idx) else None,
        rows.subset(tool_idx) if len(tool_idx) else None,
        views,
        tuple(dict.fromkeys(ok.column("manipulator").to_pylist())),
        tuple(dict.fromkeys(ok.column("object").to_pylist())),
        float(hand_effect_noise),
        int(seed),
        trials,
        float(tool_effect_noise),
        catalog,
    )


def run_learning_config(run_dir: Path | RunDir) -> tuple[LearningConfig, str]:
    """The ``[learning]`` settings of a run's experiment config (RUN/config.toml), or the
    paper's values for a run without one (an imported dataset); and where they came from."""
    path = as_run(run_dir).config_path
    if path.is_file():
        return load_config(path).learning, f"{path} [learning]"
    return LearningConfig(), "the paper's values (the run has no config.toml)"


def learning_settings(run_dir: Path | RunDir, settings: LearningConfig | None = None,
                      **overrides) -> tuple[LearningConfig, dict]:
    """The learning settings to use on a run: ``settings`` if given, else the run's own
    (run_learning_config), with every override that is not None applied and validated
    (keys of LearningConfig). Returns them and a record for metrics.json:
    ``{"from": where they came from, "overridden": {key: value}}``."""
    if settings is None:
        settings, origin = run_learning_config(run_dir)
    else:
        origin = "given by the caller"
    changed = {k: v for k, v in overrides.items() if v is not None}
    if changed:
        table = {k: list(v) if isinstance(v, tuple) else v
                 for k, v in {**asdict(settings), **changed}.items()}
        settings = parse_learning(table, "overrides:")
    return settings, {"from": origin, "overridden": changed}


def _settings_record(cfg: LearningConfig, origin: dict, hyper: dict, **more) -> dict:
    return {"hand_effect_noise": cfg.hand_effect_noise, "tool_effect_noise": cfg.tool_effect_noise,
            "seed": cfg.seed, **more, "network": hyper, "from": origin["from"],
            "overridden": origin["overridden"]}


def run_learning_data(run_dir: Path | RunDir, cfg: LearningConfig, write_cache: bool = True) -> LearningData:
    """learning_data() with the noise and seed of ``cfg``."""
    return learning_data(run_dir, cfg.hand_effect_noise, cfg.seed, write_cache,
                         cfg.tool_effect_noise)


def manipulator_views(views: pa.Table, kind: str,
                      catalog: ToolCatalog | None = None) -> dict[str, np.ndarray]:
    """{name: (n, 12) views} of the hand postures, built-in tools or (``"family"``) the
    generated tools of ``catalog`` present in the views table."""
    names = (POSTURES if kind == "hand" else TOOLS if kind == "tool"
             else (catalog or ToolCatalog.builtin()).family_names)
    present = set(views.column("shape").to_pylist())
    return {m: shape_views(views, m)[1] for m in names if m in present}


def object_views(views: pa.Table, kind: str, only: str | None = None) -> dict[str, np.ndarray]:
    """{object: (n, 12) views} usable with a manipulator of ``kind`` (its view set)."""
    present = set(views.column("shape").to_pylist())
    names = [only] if only is not None else [o for o in OBJECTS if o in present]
    out = {}
    for o in names:
        v = shape_views(views, o, kind)[1]
        if len(v):
            out[o] = v
    return out


def model_path(run_dir: Path | RunDir, name: str) -> Path:
    return as_run(run_dir).model(name)


def trained_network(run_dir: Path | RunDir, name: str, rows: AffordanceRows,
                    network_args: dict | None = None,
                    elsewhere: Path | None = None, save: bool = True) -> AffordanceNetwork:
    """The network trained on ``rows``, from RUN/models/<name>.json when that file was
    trained on exactly these rows with these hyper-parameters, else trained and saved.
    A tampered or wrong-version cached file is refused (ModelError), not overwritten.
    ``elsewhere``: a model file of another run, only read, used when it was trained on
    these very rows (one that does not load is passed over). ``save`` False: a network
    trained here is not kept (a run that cannot be written)."""
    net = AffordanceNetwork(**(network_args or {}))
    path = model_path(run_dir, name)
    wanted = training_fingerprint(*rows.arrays(), net.hyperparameters)
    if elsewhere is not None and Path(elsewhere).exists() and not path.exists():
        try:
            other = AffordanceNetwork.load(elsewhere)
        except ModelError:
            other = None
        if other is not None and other.training_fingerprint == wanted:
            return other
    if path.exists():
        cached = AffordanceNetwork.load(path)
        if cached.training_fingerprint == wanted:
            return cached
    net.fit(*rows.arrays())
    if save:
        net.save(as_run(run_dir).writable(path))
    return net


def _scores(net: AffordanceNetwork, train: AffordanceRows, test: AffordanceRows) -> dict:
    """The network's accuracy on ``test`` beside the action-only baseline trained on the
    same rows (per axis, the paper's measure; and both axes at once)."""
    acc = accuracy(net, test)
    base = action_only_accuracy(train, test, net.effect_edges)
    return {
        "train_rows": len(train), "test_rows": len(test),
        "accuracy": acc.per_axis, "accuracy_x": acc.x, "accuracy_y": acc.y,
        "accuracy_both_axes": acc.both, "unseen_test_rows": acc.unseen,
        "baseline_action_only": base.per_axis, "baseline_action_only_x": base.x,
        "baseline_action_only_y": base.y, "baseline_action_only_both_axes": base.both,
        "gain_over_baseline": acc.per_axis - base.per_axis,
    }


def _pct(fraction: float) -> str:
    return f"{round(fraction * 100):d}"


def _learning_and_network(run_dir: Path | RunDir, settings: LearningConfig | None,
                          network_args: dict | None, overrides: dict
                          ) -> tuple[LearningConfig, dict, dict]:
    """learning_settings() with ``overrides`` (keys of LearningConfig; None: not
    overridden), and the network's arguments: ``network_args`` when given (recorded as
    overridden), else the settings' own."""
    cfg, origin = learning_settings(run_dir, settings, **overrides)
    if network_args is not None:
        origin["overridden"]["network"] = dict(network_args)
    else:
        network_args = cfg.network_args()
    return cfg, origin, network_args


def evaluate_run(run_dir: Path | RunDir, *, settings: LearningConfig | None = None,
                 network_args: dict | None = None, **overrides) -> dict:
    """Run the three experiments and the selection tables on a run; returns the metrics
    (the caller writes them, report.write_metrics). The learning settings are the run's
    own ``[learning]`` (or ``settings``); ``overrides`` (hand_effect_noise, seed,
    train_fraction, tool_effect_noise, ...: keys of LearningConfig) that are not None
    override them, and metrics.json records which. An experiment whose data the run
    lacks is None, with the reason under ``not_available``."""
    start = time.perf_counter()
    cfg, origin, network_args = _learning_and_network(run_dir, settings, network_args, overrides)
    seed, train_fraction = cfg.seed, cfg.train_fraction
    data = run_learning_data(run_dir, cfg)
    hyper = AffordanceNetwork(**network_args).hyperparameters
    chance_axis = 1.0 / (len(hyper["effect_edges"]) + 1)
    experiments: dict[str, dict | None] = dict.fromkeys(EXPERIMENTS)
    not_available: dict[str, str] = {}
    pct = _pct(train_fraction)

    def run(name: str, train_name: str, train: AffordanceRows, test: AffordanceRows):
        net = trained_network(run_dir, train_name, train, network_args)
        experiments[name] = {**_scores(net, train, test), "model": f"models/{train_name}.json"}

    for kind in ("hand", "tool"):
        name = f"{kind}_{kind}"
        rows = getattr(data, kind)
        if rows is None or len(rows) < MIN_ROWS:
            not_available[name] = (f"the run has no ok {kind} trials" if rows is None else
                                   f"only {len(rows)} {kind} rows (need {MIN_ROWS})")
            continue
        train_idx, test_idx = split(len(rows), train_fraction, seed)
        run(name, f"{kind}_{pct}", rows.subset(train_idx), rows.subset(test_idx))
    if data.hand is not None and data.tool is not None:
        run("hand_tool", "hand_100", data.hand, data.tool)
    else:
        missing = " and ".join(k for k in ("hand", "tool") if getattr(data, k) is None)
        not_available["hand_tool"] = f"the run has no ok {missing} trials"

    selection: dict[str, dict | None] = {c: dict.fromkeys(SELECTIONS) for c in CRITERIA}
    for name in SELECTIONS:
        train_kind, target_kind = name.split("_")
        rows = getattr(data, train_kind)
        targets = manipulator_views(data.views, target_kind)
        objects = object_views(data.views, target_kind)
        if rows is None:
            not_available[f"selection_{name}"] = f"the run has no ok {train_kind} trials"
            continue
        if not targets or not objects:
            not_available[f"selection_{name}"] = (
                f"the views table has no {target_kind} views" if not targets
                else "the views table has no object views")
            continue
        net = trained_network(run_dir, f"{train_kind}_100", rows, network_args)
        for criterion in CRITERIA:
            selection[criterion][name] = selection_scores(net, targets, objects,
                                                          criterion=criterion)

    def figure(name, key):
        e = experiments[name]
        return None if e is None else e[key]

    return {
        "format_version": METRICS_FORMAT_VERSION,
        "package_version": __version__,
        "run": str(Path(run_dir)),
        "settings": _settings_record(cfg, origin, hyper, train_fraction=train_fraction),
        "rows": {"hand": 0 if data.hand is None else len(data.hand),
                 "tool": 0 if data.tool is None else len(data.tool)},
        "accuracy": {n: figure(n, "accuracy") for n in EXPERIMENTS},
        "accuracy_both_axes": {n: figure(n, "accuracy_both_axes") for n in EXPERIMENTS},
        "baseline_action_only": {n: figure(n, "baseline_action_only") for n in EXPERIMENTS},
        "experiments": experiments,
        "measured_success": measured_success(data.trials, tuple(hyper["effect_edges"])),
        "selection": selection["strict"],
        "selection_generous": selection["generous"],
        "not_available": not_available,
        "chance": {"per_axis": chance_axis, "both_axes": chance_axis**2},
        "paper": {"accuracy": PAPER_ACCURACY, "selection": PAPER_SELECTION},
        "seconds": round(time.perf_counter() - start, 3),
    }


# --- transfer: what one run teaches, asked of another -----------------------------------

#: (train kind)_(test kind) pairs of a transfer, in report order.
PAIRS: tuple[str, ...] = ("hand_hand", "hand_tool", "tool_hand", "tool_tool")
TRANSFER_FORMAT_VERSION = 1


def run_name(run_dir: Path | RunDir) -> str:
    """A run's name: its folder's name."""
    return as_run(run_dir).name


def transfer_path(train_run: Path | RunDir, test_run: Path | RunDir) -> Path:
    """RUN_A/report/transfer-<name of B>.json."""
    return as_run(train_run).transfer_report(as_run(test_run))


def _bin_shares(p: np.ndarray) -> np.ndarray:
    """Fraction of rows whose argmax is each bin; k tied maxima share a row by 1/k."""
    top = p == p.max(axis=1, keepdims=True)
    return (top / top.sum(axis=1, keepdims=True)).mean(axis=0)


def _bins_by_action(net: AffordanceNetwork, rows: AffordanceRows) -> dict[str, dict]:
    """Per action: the share of rows the network predicts in each effect bin (argmax per
    axis) beside the share of rows observed there."""
    h, o, a, e = rows.arrays()
    px, py = net.marginals(h, o, a)
    truth = net.effect_bins(e)
    n = net.n_effect_bins
    out = {}
    for act in Action:
        keep = a == act.value
        if not keep.any():
            continue
        out[act.label] = {
            "rows": int(keep.sum()),
            "predicted_x": _bin_shares(px[keep]).tolist(),
            "observed_x": (np.bincount(truth[keep, 0], minlength=n) / keep.sum()).tolist(),
            "predicted_y": _bin_shares(py[keep]).tolist(),
            "observed_y": (np.bincount(truth[keep, 1], minlength=n) / keep.sum()).tolist(),
        }
    return out


def _manipulator_cells(net: AffordanceNetwork, views: dict[str, np.ndarray]) -> dict[str, list]:
    """Per manipulator: the share of its views in each cell of the network's manipulator
    component bins (the block's components depend on the manipulator's features alone)."""
    k = net.n_components
    n_cells = net.component_bins ** k
    out = {}
    for name, v in views.items():
        codes = net.evidence(v, np.zeros_like(v), np.full(len(v), net.actions[0]))[:, 1:1 + k]
        cell = np.ravel_multi_index(tuple(codes.T), (net.component_bins,) * k)
        out[name] = (np.bincount(cell, minlength=n_cells) / len(v)).tolist()
    return out


def _overlap(p: list[float], q: list[float]) -> float:
    """1 - total variation distance of two distributions over the same bins."""
    return float(np.minimum(np.asarray(p), np.asarray(q)).sum())


def _effect_cells(a: LearningData, b: LearningData, edges: tuple[float, ...]) -> dict:
    """Per manipulator both runs have and action: the share of each run's ok trials in
    each effect bin of dx and of dy, and their overlap per axis."""
    def shares(trials: pa.Table) -> dict[tuple[str, str], tuple[np.ndarray, np.ndarray]]:
        ok = ok_trials(trials)
        m = np.asarray(ok.column("manipulator").to_pylist(), dtype=object)
        act = np.asarray(ok.column("action").to_pylist(), dtype=object)
        bins = effect_bins(np.column_stack([ok.column("dx").to_numpy(zero_copy_only=False),
                                            ok.column("dy").to_numpy(zero_copy_only=False)]),
                           edges)
        out = {}
        for key in set(zip(m, act, strict=True)):
            keep = (m == key[0]) & (act == key[1])
            out[key] = tuple(np.bincount(bins[keep, axis], minlength=len(edges) + 1) / keep.sum()
                             for axis in (0, 1))
        return out

    sa, sb = shares(a.trials), shares(b.trials)
    out: dict[str, dict] = {}
    for m in MANIPULATORS:
        for act in Action:
            key = (m, act.label)
            if key in sa and key in sb:
                cell = out.setdefault(m, {})[act.label] = {}
                for axis, (p, q) in zip("xy", zip(sa[key], sb[key], strict=True), strict=True):
                    cell[f"train_{axis}"], cell[f"test_{axis}"] = p.tolist(), q.tolist()
                    cell[f"overlap_{axis}"] = _overlap(p, q)
    return out


def transfer_runs(train_run: Path | RunDir, test_run: Path | RunDir, *,
                  settings: LearningConfig | None = None, network_args: dict | None = None,
                  **overrides) -> dict:
    """Train on ``train_run``'s rows (A), test on ``test_run``'s (B), each run with its own
    views: for each pair of kinds (hand_hand, hand_tool, tool_hand, tool_tool) both runs
    have, the network's accuracy, the action-only baseline trained on the same rows, and
    B's own figure (trained on B's rows of the train kind, tested on the same test rows)
    with its baseline; A's networks' tool selection on B's tool and object views, beside
    B's own hand-trained selection and B's measured success of each tool. Networks are
    cached in A/models (A's as ``evaluate`` names them; B's as
    ``transfer-<name of B>-<kind>_100``, unless B's own evaluate saved them for these
    rows); B is only read. Also says what limits the transfer: where A's hand-trained
    network puts each manipulator of both runs (``manipulator_cells``, ``looks_like``)
    and how the runs' effect bins compare cell by cell (``effect_cells``). Returns the
    result; the caller writes it (transfer_path). The learning settings are A's (its
    ``[learning]``, or ``settings``, with the ``overrides`` that are not None overriding
    them: keys of LearningConfig), for both runs' rows."""
    start = time.perf_counter()
    for run in (train_run, test_run):
        as_run(run).require_run()  # a file, a published-format folder: one line
    cfg, origin, network_args = _learning_and_network(train_run, settings, network_args,
                                                      overrides)
    a = run_learning_data(train_run, cfg)
    b = run_learning_data(test_run, cfg, write_cache=False)
    name_b = run_name(test_run)
    hyper = AffordanceNetwork(**network_args).hyperparameters
    pairs: dict[str, dict | None] = dict.fromkeys(PAIRS)
    references: dict[str, dict | None] = dict.fromkeys(PAIRS)
    not_available: dict[str, str] = {}

    def usable(data: LearningData, kind: str) -> AffordanceRows | None:
        rows = getattr(data, kind)
        return rows if rows is not None and len(rows) >= MIN_ROWS else None

    def network(data: LearningData, kind: str) -> AffordanceNetwork:
        rows = usable(data, kind)
        if data is a:
            return trained_network(train_run, f"{kind}_100", rows, network_args)
        # B's own network: the one B's evaluate saved when it was trained on these rows
        return trained_network(train_run, f"transfer-{name_b}-{kind}_100", rows, network_args,
                               elsewhere=model_path(test_run, f"{kind}_100"))

    for pair in PAIRS:
        train_kind, test_kind = pair.split("_")
        train, own, test = usable(a, train_kind), usable(b, train_kind), usable(b, test_kind)
        if test is None:
            not_available[pair] = f"{test_run} has no ok {test_kind} trials"
            continue
        if train is None:
            not_available[pair] = f"{train_run} has no ok {train_kind} trials"
        else:
            net = network(a, train_kind)
            pairs[pair] = {**_scores(net, train, test), "model": f"models/{train_kind}_100.json",
                           "bins": _bins_by_action(net, test)}
        if own is None:
            not_available[f"reference_{pair}"] = f"{test_run} has no ok {train_kind} trials"
        else:
            ours = model_path(train_run, f"transfer-{name_b}-{train_kind}_100")
            references[pair] = {**_scores(network(b, train_kind), own, test),
                                "model": str(ours if ours.exists() else
                                             model_path(test_run, f"{train_kind}_100"))}

    selection: dict[str, dict | None] = {}
    reference_selection: dict[str, dict | None] = {}
    tools, objects = manipulator_views(b.views, "tool"), object_views(b.views, "tool")
    for name in ("hand_tool", "tool_tool"):
        kind = name.split("_")[0]
        selection[name] = reference_selection[name] = None
        if not tools or not objects:
            not_available[f"selection_{name}"] = (f"{test_run} has no "
                                                  f"{'tool' if not tools else 'object'} views")
            continue
        if usable(a, kind) is not None:
            selection[name] = selection_scores(network(a, kind), tools, objects)
        else:
            not_available[f"selection_{name}"] = f"{train_run} has no ok {kind} trials"
        if usable(b, kind) is not None:
            reference_selection[name] = selection_scores(network(b, kind), tools, objects)

    # what limits a transfer: where the hand-trained network puts each run's manipulators
    # (B's tool that falls in the cells of A's straight hand is predicted to act like it),
    # and how far apart the runs' effects are, cell by cell
    cells: dict[str, dict] = {}
    looks_like: dict[str, dict[str, float]] = {}
    if usable(a, "hand") is not None:
        net = network(a, "hand")
        cells = {"train": _manipulator_cells(net, manipulator_views(a.views, "hand")),
                 "test": _manipulator_cells(net, {**manipulator_views(b.views, "hand"),
                                                  **manipulator_views(b.views, "tool")})}
        looks_like = {m: {p: _overlap(c, cp) for p, cp in cells["train"].items()}
                      for m, c in cells["test"].items()}
    effect_cells = _effect_cells(a, b, tuple(hyper["effect_edges"]))

    counts = measured_success_counts(b.trials, tuple(hyper["effect_edges"]))
    tool_counts = {act: {m: c for m, c in by.items() if m in TOOLS} for act, by in counts.items()}
    tool_counts = {act: by for act, by in tool_counts.items() if by}

    def figure(table: dict, key: str) -> dict:
        return {p: None if table[p] is None else table[p][key] for p in PAIRS}

    return {
        "format_version": TRANSFER_FORMAT_VERSION,
        "package_version": __version__,
        "train": str(train_run),
        "test": str(test_run),
        "settings": _settings_record(cfg, origin, hyper),
        "rows": {"train": {k: 0 if getattr(a, k) is None else len(getattr(a, k))
                           for k in ("hand", "tool")},
                 "test": {k: 0 if getattr(b, k) is None else len(getattr(b, k))
                          for k in ("hand", "tool")}},
        "accuracy": figure(pairs, "accuracy"),
        "accuracy_both_axes": figure(pairs, "accuracy_both_axes"),
        "baseline_action_only": figure(pairs, "baseline_action_only"),
        "reference": figure(references, "accuracy"),
        "reference_baseline_action_only": figure(references, "baseline_action_only"),
        "pairs": pairs,
        "references": references,
        "selection": selection,
        "reference_selection": reference_selection,
        "measured_success": {act: {m: s / n for m, (s, n) in by.items()}
                             for act, by in tool_counts.items()},
        "measured_success_counts": {act: {m: list(c) for m, c in by.items()}
                                    for act, by in tool_counts.items()},
        "manipulator_cells": cells,
        "looks_like": looks_like,
        "effect_cells": effect_cells,
        "not_available": not_available,
        "seconds": round(time.perf_counter() - start, 3),
    }


def choose_training(data: LearningData, train: str) -> str:
    """Which rows a query network is trained on: ``hand``, ``tool`` or ``auto`` (hands if
    the run has hand trials, else tools)."""
    if train == "auto":
        train = "hand" if data.hand is not None else "tool"
    if train not in ("hand", "tool"):
        raise ConfigError(f"unknown training set {train!r}; known: auto, hand, tool")
    if getattr(data, train) is None:
        raise DatasetError(f"the run has no ok {train} trials to train on")
    return train


def query_views(data: LearningData, manipulator: str, obj: str) -> tuple[np.ndarray, np.ndarray]:
    """The views of a manipulator and of an object (from the object's view set for that
    kind of manipulator), refusing unknown names or shapes without views."""
    from ..core.names import object_kind

    kind = data.catalog.manipulator(manipulator).kind
    object_kind(obj)
    m = shape_views(data.views, manipulator)[1]
    o = shape_views(data.views, obj, kind)[1]
    for name, v in ((manipulator, m), (obj, o)):
        if len(v) == 0:
            raise DatasetError(f"the run's views table has no views of {name}")
    return m, o


# --- the tool benchmark: tools the robot never saw ----------------------------------------


def tool_benchmark(run_dir: Path | RunDir, settings: LearningConfig | None = None
                   ) -> tuple[dict, dict] | None:
    """For a run with a tool family: per action, every family tool's selection score by
    the network trained on every hand trial (strict criterion, over every view of the
    tool x every object view, as in evaluate) beside its measured success (the share of
    its ok trials whose effect reached the action's strict bins), summarised by ROC AUC,
    Spearman correlation and top-5 precision (evaluation.benchmark_summary); the same
    for the network trained on the three classic tools (``baseline_tool_trained``).
    Returns ({action: ...}, metrics.json "tool_benchmark"; a record of how it was made),
    or None when the run has no family."""
    start = time.perf_counter()
    catalog = ToolCatalog.of_run(run_dir)
    names = catalog.family_names
    if not names:
        return None

    cfg, _ = learning_settings(run_dir, settings)
    data = run_learning_data(run_dir, cfg)
    for kind in ("hand", "tool"):
        if getattr(data, kind) is None:
            raise DatasetError(f"{run_dir}: the tool benchmark needs ok {kind} trials to train on")
    present = set(data.views.column("shape").to_pylist())
    unseen = [n for n in names if n not in present]
    if unseen:
        raise DatasetError(f"{run_dir}: the views table has no views of family tools "
                           f"{', '.join(unseen[:5])}{' ...' if len(unseen) > 5 else ''}")
    tools = {n: shape_views(data.views, n)[1] for n in names}
    objects = object_views(data.views, "tool")
    args = cfg.network_args()
    edges = tuple(cfg.effect_edges)
    success = measured_success(data.trials, edges)
    counts = measured_success_counts(data.trials, edges)
    actions = tuple(a for a in success if any(n in success[a] for n in names))
    hand = trained_network(run_dir, "hand_100", data.hand, args)
    tool = trained_network(run_dir, "tool_100", data.tool, args)
    hand_scores = selection_scores(hand, tools, objects, actions, "strict")
    tool_scores = selection_scores(tool, tools, objects, actions, "strict")
    out: dict = {}
    for a in actions:
        truth = {n: success[a][n] for n in names if n in success[a]}
        out[a] = {**benchmark_summary(hand_scores[a], truth),
                  "baseline_tool_trained": benchmark_summary(tool_scores[a], truth),
                  "tools": {n: {"score": hand_scores[a][n], "score_tool_trained": tool_scores[a][n],
                                "success": truth.get(n),
                                "trials": counts[a].get(n, (0, 0))[1],
                                "parameters": catalog.parameters(n)} for n in names}}
    meta = {"networks": {"hand_trained": "models/hand_100.json",
                         "tool_trained": "models/tool_100.json"},
            "criterion": "strict", "success_threshold": 0.5, "tools": len(names),
            "seconds": round(time.perf_counter() - start, 3)}
    return out, meta


__all__ = [
    "HAND_EFFECT_NOISE",
    "LearningData",
    "PAIRS",
    "choose_training",
    "evaluate_run",
    "learning_data",
    "learning_settings",
    "manipulator_views",
    "model_path",
    "object_views",
    "query_views",
    "run_learning_config",
    "run_learning_data",
    "run_name",
    "tool_benchmark",
    "trained_network",
    "transfer_path",
    "transfer_runs",
]
