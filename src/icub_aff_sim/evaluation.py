"""Evaluation of the affordance network as the 2017 paper did it (REFERENCE section 7).

Effect prediction accuracy on three experiments (hand 80/20, tool 80/20, hand 100 ->
tool 100), tool selection with the strict ("two vs three") and generous ("two vs two")
criteria, view-averaged queries, and the regression of predicted effect bins against
a golden file.

The pure part takes arrays (AffordanceRows) and networks; the run part reads a run
directory through dataset.py, caches the affordance table (RUN/affordances.parquet)
and the trained networks (RUN/models/*.json) and reuses them while their inputs are
unchanged.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa

from . import __version__
from .dataset import (
    AFFORDANCE_H_COLUMNS,
    AFFORDANCE_O_COLUMNS,
    AFFORDANCES_FILE,
    atomic_write_bytes,
    expand_affordances,
    read_affordances,
    read_trials,
    read_views,
    shape_views,
    write_affordances,
)
from .errors import ConfigError, DatasetError, ModelError
from .network import EFFECT_EDGES, AffordanceNetwork, training_fingerprint
from .vocabulary import ACTION_NAMES, MANIPULATORS, OBJECTS, POSTURES, TOOLS, Action

EXPERIMENTS: tuple[str, ...] = ("hand_hand", "tool_tool", "hand_tool")
SELECTIONS: tuple[str, ...] = ("hand_tool", "tool_tool", "hand_hand")
CRITERIA: tuple[str, ...] = ("strict", "generous")
#: The paper's effect noise for hand data [m] (REFERENCE section 5); tool data had none.
HAND_EFFECT_NOISE = 0.02
MIN_ROWS = 10  # fewer expanded rows than this: an experiment is not available

#: Published accuracies (REFERENCE section 7), per axis averaged.
PAPER_ACCURACY: dict[str, float] = {"hand_hand": 0.72, "tool_tool": 0.58, "hand_tool": 0.53}
_ONE = {"stick": 1.0, "hook": 1.0, "rake": 1.0}
#: Published tool selection, strict criterion: HT = trained on hands, TT = on tools.
PAPER_SELECTION: dict[str, dict[str, dict[str, float]]] = {
    "hand_tool": {"tapFromRight": dict(_ONE), "tapFromLeft": dict(_ONE),
                  "draw": {"stick": 0.54, "hook": 0.62, "rake": 1.0}, "push": dict(_ONE)},
    "tool_tool": {"tapFromRight": dict(_ONE), "tapFromLeft": dict(_ONE),
                  "draw": {"stick": 0.15, "hook": 0.15, "rake": 0.46}, "push": dict(_ONE)},
}
METRICS_FORMAT_VERSION = 1


# --- rows --------------------------------------------------------------------------

@dataclass(frozen=True)
class AffordanceRows:
    """Expanded rows as arrays: features (n, 12) each, action ids (n,), effects (n, 2) [m]."""

    manipulator_features: np.ndarray
    object_features: np.ndarray
    actions: np.ndarray
    effects: np.ndarray
    manipulator: np.ndarray
    object: np.ndarray

    @classmethod
    def from_table(cls, table: pa.Table) -> AffordanceRows:
        def matrix(cols):
            return np.column_stack([table.column(c).to_numpy(zero_copy_only=False)
                                    for c in cols]).astype(np.float64)

        labels = {a.label: a.value for a in Action}
        actions = np.asarray([labels[a] for a in table.column("action").to_pylist()], np.int64)
        return cls(
            matrix(AFFORDANCE_H_COLUMNS), matrix(AFFORDANCE_O_COLUMNS), actions,
            matrix(("dx", "dy")),
            np.asarray(table.column("manipulator").to_pylist(), dtype=object),
            np.asarray(table.column("object").to_pylist(), dtype=object),
        )

    def __len__(self) -> int:
        return len(self.actions)

    def subset(self, index: np.ndarray) -> AffordanceRows:
        return AffordanceRows(self.manipulator_features[index], self.object_features[index],
                              self.actions[index], self.effects[index],
                              self.manipulator[index], self.object[index])

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return self.manipulator_features, self.object_features, self.actions, self.effects


def split(n: int, train_fraction: float = 0.8, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A seeded random split of n rows: (train indices, test indices)."""
    if not 0.0 < train_fraction < 1.0:
        raise ConfigError(f"train fraction must be within (0, 1), got {train_fraction}")
    perm = np.random.default_rng(seed).permutation(n)
    k = int(math.floor(n * train_fraction))
    return np.sort(perm[:k]), np.sort(perm[k:])


# --- accuracy ------------------------------------------------------------------------

@dataclass(frozen=True)
class Accuracy:
    """Effect prediction on test rows. ``per_axis`` is the paper's measure: one point per
    correct axis, over 2 x rows; ``both`` counts rows with both axes right."""

    rows: int
    x: float
    y: float
    both: float
    unseen: float  # fraction of test rows whose parent configuration was never trained on

    @property
    def per_axis(self) -> float:
        return (self.x + self.y) / 2.0


def _argmax_credit(p: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """1 where the true bin is the argmax; 1/k where it is one of k tied maxima (the
    expected score of breaking the tie at random): a uniform posterior (an unseen
    parent configuration) scores 1/5, as the paper's code counted it."""
    top = p == p.max(axis=1, keepdims=True)
    return top[np.arange(len(p)), truth] / top.sum(axis=1)


def accuracy(network: AffordanceNetwork, rows: AffordanceRows) -> Accuracy:
    """Accuracy of argmax p(EffectX|...) and argmax p(EffectY|...) against the true bins
    (ties scored by their expected credit, see _argmax_credit)."""
    if len(rows) == 0:
        raise DatasetError("no test rows")
    h, o, a, e = rows.arrays()
    px, py = network.marginals(h, o, a)
    truth = network.effect_bins(e)
    ok_x = _argmax_credit(px, truth[:, 0])
    ok_y = _argmax_credit(py, truth[:, 1])
    seen = network.seen(h, o, a)
    return Accuracy(len(rows), float(ok_x.mean()), float(ok_y.mean()),
                    float((ok_x * ok_y).mean()), float(1.0 - seen.mean()))


# --- selection -----------------------------------------------------------------------

def criterion_met(posteriors: np.ndarray, action: str | int | Action,
                  criterion: str = "strict") -> np.ndarray:
    """Per 5x5 posterior (rows EffectX, columns EffectY), whether it promises the action's
    effect: strict "two vs three" (the two bins on the wanted side beat the other three)
    or generous "two vs two" (they beat the two bins on the other side)."""
    p = np.asarray(posteriors, dtype=np.float64)
    if p.ndim == 2:
        p = p[None]
    if p.shape[1:] != (5, 5):
        raise ModelError(f"selection criteria need 5x5 posteriors, got {p.shape[1:]}")
    if criterion not in CRITERIA:
        raise ConfigError(f"unknown criterion {criterion!r}; known: {', '.join(CRITERIA)}")
    act = Action.parse(action)
    cols, rows = p.sum(axis=1), p.sum(axis=2)  # marginal of EffectY, of EffectX
    axis = cols if act in (Action.TAP_FROM_RIGHT, Action.TAP_FROM_LEFT) else rows
    low, high = axis[:, 0:2].sum(1), axis[:, 3:5].sum(1)
    wanted_low = act in (Action.TAP_FROM_RIGHT, Action.PUSH)
    if criterion == "strict":
        return low > axis[:, 2:5].sum(1) if wanted_low else high > axis[:, 0:3].sum(1)
    return low > high if wanted_low else high > low


def pair_views(manipulator_views: np.ndarray, object_views: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every (manipulator view, object view) pair as two aligned (n_m * n_o, 12) arrays."""
    n_o = len(object_views)
    return (np.repeat(manipulator_views, n_o, axis=0),
            np.tile(object_views, (len(manipulator_views), 1)))


def selection_scores(
    network: AffordanceNetwork,
    manipulators: dict[str, np.ndarray],
    objects: dict[str, np.ndarray],
    actions: tuple[str, ...] = ACTION_NAMES,
    criterion: str = "strict",
) -> dict[str, dict[str, float]]:
    """{action: {manipulator: fraction of (manipulator view x object view) queries whose
    posterior meets the criterion}}, over every object's views."""
    obj = np.concatenate(list(objects.values())) if objects else np.zeros((0, 12))
    if len(obj) == 0:
        raise DatasetError("no object views to select with")
    out: dict[str, dict[str, float]] = {a: {} for a in actions}
    for name, views in manipulators.items():
        h, o = pair_views(views, obj)
        for a in actions:
            ids = np.full(len(h), Action.parse(a).value)
            met = criterion_met(network.posteriors(h, o, ids), a, criterion)
            out[a][name] = float(met.mean())
    return out


def average_posterior(network: AffordanceNetwork, manipulator_views: np.ndarray,
                      object_views: np.ndarray, action: str | int | Action) -> tuple[np.ndarray, float]:
    """The 5x5 posterior averaged over every (manipulator view, object view) pair, and the
    fraction of those pairs whose parent configuration was seen in training."""
    h, o = pair_views(manipulator_views, object_views)
    ids = np.full(len(h), Action.parse(action).value)
    return network.posteriors(h, o, ids).mean(axis=0), float(network.seen(h, o, ids).mean())


def bin_labels(edges: tuple[float, ...] = EFFECT_EDGES) -> list[str]:
    """Human labels of the effect bins [m], e.g. ``< -0.06``, ``[-0.06, -0.025)``."""
    labels = [f"< {edges[0]:g}"]
    labels += [f"[{lo:g}, {hi:g})" for lo, hi in zip(edges[:-1], edges[1:], strict=True)]
    return [*labels, f">= {edges[-1]:g}"]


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


def load_views(run_dir: Path) -> pa.Table:
    path = Path(run_dir) / "views" / "views.parquet"
    if not path.exists():
        raise DatasetError(f"{run_dir} has no views table ({path}): render the shapes with "
                           f"`icub-aff-sim imagine ... --out {Path(run_dir) / 'views'}`")
    return read_views(path)


def learning_data(run_dir: Path, hand_effect_noise: float = HAND_EFFECT_NOISE,
                  seed: int = 0) -> LearningData:
    """The run's affordance rows, split by kind. Reuses RUN/affordances.parquet when it
    was made from the same trials, views, noise and seed; otherwise expands the ok trials
    (hand rows with uniform effect noise of half-width ``hand_effect_noise`` [m], tool
    rows without, as in the paper) and writes it."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise DatasetError(f"run directory {run_dir} does not exist")
    trials = read_trials(run_dir)
    views = load_views(run_dir)
    status = np.asarray(trials.column("status").to_pylist(), dtype=object)
    ok = trials.filter(pa.array(status == "ok"))
    if ok.num_rows == 0:
        raise DatasetError(f"{run_dir} has no ok trials (RUN/trials/part-*.parquet)")
    meta_wanted = {
        "format_version": "1",
        "hand_effect_noise": repr(float(hand_effect_noise)),
        "tool_effect_noise": "0.0",
        "seed": str(int(seed)),
        "inputs": _inputs_digest(trials, views),
    }
    table = None
    if (run_dir / AFFORDANCES_FILE).exists():
        try:
            cached, meta = read_affordances(run_dir)
            if all(meta.get(k) == v for k, v in meta_wanted.items()):
                table = cached
        except DatasetError:
            table = None  # unreadable cache: rebuilt below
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
        tool = expand_affordances(ok.filter(pa.array(kinds == "tool")), views, 0.0, seed)
        table = pa.concat_tables([hand, tool])
        write_affordances(table, run_dir, meta_wanted)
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
    )


def manipulator_views(views: pa.Table, kind: str) -> dict[str, np.ndarray]:
    """{name: (n, 12) views} of the hand postures or tools present in the views table."""
    names = POSTURES if kind == "hand" else TOOLS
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


def model_path(run_dir: Path, name: str) -> Path:
    return Path(run_dir) / "models" / f"{name}.json"


def trained_network(run_dir: Path, name: str, rows: AffordanceRows,
                    network_args: dict | None = None) -> AffordanceNetwork:
    """The network trained on ``rows``, from RUN/models/<name>.json when that file was
    trained on exactly these rows with these hyper-parameters, else trained and saved.
    A tampered or wrong-version cached file is refused (ModelError), not overwritten."""
    net = AffordanceNetwork(**(network_args or {}))
    path = model_path(run_dir, name)
    wanted = training_fingerprint(*rows.arrays(), net.hyperparameters)
    if path.exists():
        cached = AffordanceNetwork.load(path)
        if cached.training_fingerprint == wanted:
            return cached
    net.fit(*rows.arrays())
    net.save(path)
    return net


def _pct(fraction: float) -> str:
    return f"{round(fraction * 100):d}"


def evaluate_run(
    run_dir: Path,
    hand_effect_noise: float = HAND_EFFECT_NOISE,
    seed: int = 0,
    train_fraction: float = 0.8,
    network_args: dict | None = None,
) -> dict:
    """Run the three experiments and the selection tables on a run; returns the metrics
    (the caller writes them, report.write_metrics). An experiment whose data the run
    lacks is None, with the reason under ``not_available``."""
    start = time.perf_counter()
    data = learning_data(run_dir, hand_effect_noise, seed)
    hyper = AffordanceNetwork(**(network_args or {})).hyperparameters
    chance_axis = 1.0 / (len(hyper["effect_edges"]) + 1)
    experiments: dict[str, dict | None] = dict.fromkeys(EXPERIMENTS)
    not_available: dict[str, str] = {}
    pct = _pct(train_fraction)

    def run(name: str, train_name: str, train: AffordanceRows, test: AffordanceRows):
        net = trained_network(run_dir, train_name, train, network_args)
        acc = accuracy(net, test)
        experiments[name] = {
            "train_rows": len(train), "test_rows": len(test),
            "accuracy": acc.per_axis, "accuracy_x": acc.x, "accuracy_y": acc.y,
            "accuracy_both_axes": acc.both, "unseen_test_rows": acc.unseen,
            "model": f"models/{train_name}.json",
        }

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
        "settings": {"hand_effect_noise": data.hand_effect_noise, "tool_effect_noise": 0.0,
                     "seed": data.seed, "train_fraction": train_fraction, "network": hyper},
        "rows": {"hand": 0 if data.hand is None else len(data.hand),
                 "tool": 0 if data.tool is None else len(data.tool)},
        "accuracy": {n: figure(n, "accuracy") for n in EXPERIMENTS},
        "accuracy_both_axes": {n: figure(n, "accuracy_both_axes") for n in EXPERIMENTS},
        "experiments": experiments,
        "selection": selection["strict"],
        "selection_generous": selection["generous"],
        "not_available": not_available,
        "chance": {"per_axis": chance_axis, "both_axes": chance_axis**2},
        "paper": {"accuracy": PAPER_ACCURACY, "selection": PAPER_SELECTION},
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
    from .vocabulary import manipulator as lookup_manipulator
    from .vocabulary import object_kind

    kind = lookup_manipulator(manipulator).kind
    object_kind(obj)
    m = shape_views(data.views, manipulator)[1]
    o = shape_views(data.views, obj, kind)[1]
    for name, v in ((manipulator, m), (obj, o)):
        if len(v) == 0:
            raise DatasetError(f"the run's views table has no views of {name}")
    return m, o


# --- regression ----------------------------------------------------------------------

GOLDEN_FORMAT_VERSION = 1


def regression_predictions(run_dir: Path, hand_effect_noise: float = HAND_EFFECT_NOISE,
                           seed: int = 0, network_args: dict | None = None) -> dict:
    """Predicted effect bins and view-averaged posteriors for the fixed query set:
    every manipulator x object of the run's ok trials x every action, asked of the
    network trained on all hand rows and of the one trained on all tool rows (those the
    run has). Keys ``<network>/<manipulator>/<object>/<action>``."""
    data = learning_data(run_dir, hand_effect_noise, seed)
    predictions = {}
    for kind in ("hand", "tool"):
        rows = getattr(data, kind)
        if rows is None:
            continue
        net = trained_network(run_dir, f"{kind}_100", rows, network_args)
        for m in data.trial_manipulators:
            for o in data.trial_objects:
                mv, ov = query_views(data, m, o)
                for a in ACTION_NAMES:
                    p, _ = average_posterior(net, mv, ov, a)
                    predictions[f"{kind}_100/{m}/{o}/{a}"] = {
                        "bins": [int(p.sum(axis=1).argmax()), int(p.sum(axis=0).argmax())],
                        "posterior": np.round(p, 10).tolist(),
                    }
    return {
        "format_version": GOLDEN_FORMAT_VERSION,
        "settings": {"hand_effect_noise": data.hand_effect_noise, "seed": data.seed,
                     "network": AffordanceNetwork(**(network_args or {})).hyperparameters},
        "predictions": dict(sorted(predictions.items())),
    }


def compare_golden(current: dict, golden: dict, tolerance: float = 1e-6) -> list[str]:
    """Every difference between two regression_predictions() results: changed settings,
    queries added or gone, changed bins, posteriors differing by more than ``tolerance``."""
    changes = []
    if golden.get("format_version") != GOLDEN_FORMAT_VERSION:
        return [f"golden file format version {golden.get('format_version')}, expected "
                f"{GOLDEN_FORMAT_VERSION}: rewrite it with --update"]
    for key in sorted(set(current["settings"]) | set(golden.get("settings", {}))):
        was, now = golden.get("settings", {}).get(key), current["settings"].get(key)
        if was != now:
            changes.append(f"setting {key}: {was} -> {now}")
    old, new = golden.get("predictions", {}), current["predictions"]
    for key in sorted(set(old) | set(new)):
        if key not in new:
            changes.append(f"{key}: query gone (was bins {old[key]['bins']})")
            continue
        if key not in old:
            changes.append(f"{key}: new query (bins {new[key]['bins']})")
            continue
        diff = float(np.abs(np.asarray(new[key]["posterior"]) -
                            np.asarray(old[key]["posterior"])).max())
        if old[key]["bins"] != new[key]["bins"]:
            changes.append(f"{key}: bins (x, y) {tuple(old[key]['bins'])} -> "
                           f"{tuple(new[key]['bins'])}, max |dP| {diff:.3g}")
        elif diff > tolerance:
            changes.append(f"{key}: posterior changed, max |dP| {diff:.3g} > {tolerance:g}")
    return changes


def write_golden(path: Path, predictions: dict) -> Path:
    """Write a regression_predictions() result as JSON, one line per query (readable diffs)."""
    entries = [f"  {json.dumps(k)}: {json.dumps(v)}" for k, v in predictions["predictions"].items()]
    text = "\n".join([
        "{",
        f' "format_version": {json.dumps(predictions["format_version"])},',
        f' "settings": {json.dumps(predictions["settings"], sort_keys=True)},',
        ' "predictions": {',
        ",\n".join(entries),
        " }",
        "}",
    ]) + "\n"
    atomic_write_bytes(Path(path), text.encode())
    return Path(path)


def read_golden(path: Path) -> dict:
    path = Path(path)
    if not path.exists():
        raise DatasetError(f"golden file {path} does not exist: create it with --update")
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DatasetError(f"golden file {path} is not readable JSON: {exc}") from None
    if not isinstance(data, dict) or "predictions" not in data:
        raise DatasetError(f"{path} is not a golden file of `icub-aff-sim regress`")
    return data


__all__ = [
    "Accuracy",
    "AffordanceRows",
    "CRITERIA",
    "EXPERIMENTS",
    "HAND_EFFECT_NOISE",
    "LearningData",
    "PAPER_ACCURACY",
    "PAPER_SELECTION",
    "accuracy",
    "average_posterior",
    "bin_labels",
    "choose_training",
    "compare_golden",
    "criterion_met",
    "evaluate_run",
    "learning_data",
    "manipulator_views",
    "object_views",
    "query_views",
    "read_golden",
    "regression_predictions",
    "selection_scores",
    "split",
    "trained_network",
    "write_golden",
]
