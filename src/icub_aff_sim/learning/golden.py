"""Golden files of predicted effect bins: write, compare, report what changed.

A golden file pins what the networks of a run predict for every manipulator x object
x action of its trials (bins and view-averaged posteriors) and the effects behind them
(each cell's count, mean and sd of dx and dy); `icub-aff-sim regress` compares a run
with it, so a change of the simulator, the imagination or the learning that moves a
prediction is seen.

Numerical noise is told from a change by the trials themselves (golden_stats.py).
Where the trials are the same bit for bit, every moved prediction is a change (of the
views or the learning); where they differ, moved predictions count only when the
effects changed.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import LearningConfig
from ..core.errors import DatasetError
from ..core.io import atomic_write_bytes
from ..core.names import ACTION_NAMES
from .cache import trained_network
from .golden_stats import effect_shifts, paired_shifts
from .metrics import average_posterior
from .network import AffordanceNetwork
from .rows import learning_data, query_views
from .settings import resolve_settings

GOLDEN_FORMAT_VERSION = 2
#: Golden files this version reads (1: predictions only, compared as they are).
READABLE_VERSIONS = (1, 2)
#: The nudge of the noise probe [m]: every ok trial of the golden run simulated again with
#: its object placed this much further in x and nearer in y, as the last bits of another CPU's
#: kernels would place it (measured on the paper run: the same shares of trials move, by
#: the same centimetres, as under OpenBLAS's and libm's own kernels).
PROBE_NUDGE = 1e-9


def regression_predictions(run_dir: Path, *, settings: LearningConfig | None = None,
                           network_args: dict | None = None,
                           probe: dict[str, float] | None = None, **overrides) -> dict:
    """Predicted effect bins and view-averaged posteriors for the fixed query set:
    every manipulator x object of the run's ok trials x every action, asked of the
    network trained on all hand rows and of the one trained on all tool rows (those the
    run has). Keys ``<network>/<manipulator>/<object>/<action>``. Learning settings as
    in experiments.evaluate_run (the run's ``[learning]``, overridden by the arguments that
    are not None); a tool effect noise is recorded only when it is not 0, so golden files
    without that setting stay valid."""
    from ..storage.rundir import as_run

    run = as_run(run_dir)  # one RunDir: the trials table is read once for all below
    resolved = resolve_settings(run, settings, network_args, **overrides)
    network_args = resolved.network_args
    data = learning_data(run, resolved.config)
    predictions = {}
    for kind in ("hand", "tool"):
        rows = getattr(data, kind)
        if rows is None:
            continue
        net = trained_network(run, f"{kind}_100", rows, network_args)
        for m in data.trial_manipulators:
            for o in data.trial_objects:
                mv, ov = query_views(data, m, o)
                for a in ACTION_NAMES:
                    p, _ = average_posterior(net, mv, ov, a)
                    predictions[f"{kind}_100/{m}/{o}/{a}"] = {
                        "bins": [int(p.sum(axis=1).argmax()), int(p.sum(axis=0).argmax())],
                        "posterior": np.round(p, 10).tolist(),
                    }
    recorded = {"hand_effect_noise": data.hand_effect_noise, "seed": data.seed,
                "network": AffordanceNetwork(**network_args).hyperparameters}
    if data.tool_effect_noise:
        recorded["tool_effect_noise"] = data.tool_effect_noise
    return {
        "format_version": GOLDEN_FORMAT_VERSION,
        "settings": recorded,
        "effects": effect_summary(run),
        "trials": trial_effects(run, probe),
        "predictions": dict(sorted(predictions.items())),
    }


def ok_trial_effects(run_dir: Path) -> tuple[dict, np.ndarray, list[str]]:
    from ..storage.rundir import as_run
    from ..storage.schema import ok_mask

    table = as_run(run_dir).trials()
    ok = ok_mask(table)
    cols = {c: np.asarray(table.column(c).to_pylist(), dtype=object)[ok]
            for c in ("trial_id", "manipulator", "object", "action")}
    values = np.column_stack([np.asarray(table.column(c).to_pylist(), dtype=float)[ok]
                              for c in ("init_x", "init_y", "dx", "dy")])
    keys = ["/".join(k) for k in zip(cols["manipulator"], cols["object"], cols["action"],
                                     strict=True)]
    return cols, values, keys


def effect_summary(run_dir: Path) -> dict:
    """Per cell ``<manipulator>/<object>/<action>`` of the run's ok trials: their count,
    the mean and the sample sd (0 for one trial) of dx and dy [m], rounded to 1e-12 m."""
    _, values, keys = ok_trial_effects(run_dir)
    cells: dict[str, list[int]] = {}
    for i, key in enumerate(keys):
        cells.setdefault(key, []).append(i)
    out = {}
    for key in sorted(cells):
        x = values[cells[key], 2:]
        sd = x.std(axis=0, ddof=1) if len(x) > 1 else np.zeros(2)
        out[key] = {"n": len(x), "mean": np.round(x.mean(axis=0), 12).tolist(),
                    "sd": np.round(sd, 12).tolist()}
    return out


def trial_effects(run_dir: Path, probe: dict[str, float] | None = None) -> dict:
    """Per ok trial id: [init_x, init_y, dx, dy] [m] rounded to 1e-12 m (the pairs of the
    noise-aware comparison), and with ``probe`` (:func:`noise_probe`) a fifth value: how
    far the trial's effect moved under the probe's nudge [m], unrounded."""
    cols, values, _ = ok_trial_effects(run_dir)
    out = {}
    for t, v in sorted(zip(cols["trial_id"], values, strict=True)):
        out[t] = np.round(v, 12).tolist()
        if probe is not None and t in probe:
            out[t].append(float(probe[t]))
    return out


@dataclass(frozen=True)
class RegressionReport:
    """What moved against a golden file: ``changes`` count (exit 1), ``noise`` is what
    moved within the campaign's own sampling spread (said, not counted)."""

    changes: tuple[str, ...]
    noise: tuple[str, ...]
    trials_identical: bool | None  #: None: the golden file holds no effects

    def to_json(self) -> dict:
        return {"changes": list(self.changes), "noise": list(self.noise),
                "trials_identical": self.trials_identical}


def compare_golden(current: dict, golden: dict, tolerance: float | None = None
                   ) -> RegressionReport:
    """Compare two regression_predictions() results (see the module docstring).

    Changed settings, queries added or gone and moved effects are changes. Predictions
    (bins, and posteriors differing by more than ``tolerance``, default 1e-6) are
    changes where the trials are identical, where the effects moved, where the golden
    file has no effects, or always when ``tolerance`` is given (strict: compare the
    predictions whatever the trials); otherwise they are noise."""
    if golden.get("format_version") not in READABLE_VERSIONS:
        return RegressionReport((f"golden file format version {golden.get('format_version')}, "
                                 f"expected {GOLDEN_FORMAT_VERSION}: rewrite it with --update",),
                                (), None)
    strict = tolerance is not None
    tolerance = 1e-6 if tolerance is None else tolerance
    changes = []
    for key in sorted(set(current["settings"]) | set(golden.get("settings", {}))):
        was, now = golden.get("settings", {}).get(key), current["settings"].get(key)
        if was != now:
            changes.append(f"setting {key}: {was} -> {now}")
    identical = None
    predictions_count = True
    yardstick = ""
    if isinstance(golden.get("effects"), dict) and "effects" in current:
        identical = golden["effects"] == current["effects"] and _same_trials(
            golden.get("trials"), current.get("trials"))
        if not identical:
            paired = None
            if isinstance(golden.get("trials"), dict) and "trials" in current:
                paired = paired_shifts(current["trials"], golden["trials"], golden["effects"])
            if paired is not None:
                shifts, worst = paired
                yardstick = (f"paired with the golden trials, the strongest group at "
                             f"{worst:.2f} of its threshold")
            else:
                shifts, worst = effect_shifts(current["effects"], golden["effects"])
                yardstick = f"every cell's mean within |z| {worst:.1f} of the golden one"
            changes += shifts
            predictions_count = strict or bool(shifts)
    moved = _prediction_changes(golden.get("predictions", {}), current["predictions"], tolerance)
    noise: list[str] = []
    if predictions_count:
        changes += moved
    elif moved:
        noise.append(f"the trials differ by numerical noise only ({yardstick}): "
                     f"{len(moved)} predictions moved within it")
        noise += moved
    else:
        noise.append(f"the trials differ by numerical noise only ({yardstick}); "
                     "no prediction moved")
    return RegressionReport(tuple(changes), tuple(noise), identical)


def _same_trials(golden: dict | None, current: dict | None) -> bool:
    """The same ok trials with the same placements and effects (the probe aside)."""
    if golden is None or current is None:
        return True  # nothing more to compare than the cells' effects
    return golden.keys() == current.keys() and all(
        golden[t][:4] == current[t][:4] for t in golden)


def _prediction_changes(old: dict, new: dict, tolerance: float) -> list[str]:
    changes = []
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
    """Write a regression_predictions() result as JSON, one line per cell, trial and query
    (readable diffs)."""
    def section(name: str) -> str:
        lines = (f"  {json.dumps(k)}: {json.dumps(v)}" for k, v in predictions[name].items())
        return f' "{name}": {{\n' + ",\n".join(lines) + "\n }"

    text = "\n".join([
        "{",
        f' "format_version": {json.dumps(predictions["format_version"])},',
        f' "settings": {json.dumps(predictions["settings"], sort_keys=True)},',
        ",\n".join(section(name) for name in ("effects", "trials", "predictions")),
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
    problem = _golden_problem(data)
    if problem:
        raise DatasetError(f"golden file {path} is damaged ({problem}): rewrite it with --update")
    return data


def _numbers(v, n: tuple[int, ...]) -> bool:
    return (isinstance(v, list) and len(v) in n
            and all(isinstance(x, int | float) and not isinstance(x, bool) for x in v))


def _golden_problem(data: dict) -> str | None:
    """What is malformed in a parsed golden file's effects and trials, or None."""
    effects, trials = data.get("effects"), data.get("trials")
    if effects is not None:
        if not isinstance(effects, dict):
            return "'effects' is not an object"
        for key, cell in effects.items():
            if not (isinstance(cell, dict) and isinstance(cell.get("n"), int)
                    and _numbers(cell.get("mean"), (2,)) and _numbers(cell.get("sd"), (2,))):
                return f"effects {key!r} is not {{n, mean: [dx, dy], sd: [dx, dy]}}"
    if trials is not None:
        if not isinstance(trials, dict):
            return "'trials' is not an object"
        for key, row in trials.items():
            if not _numbers(row, (4, 5)):
                return f"trial {key!r} is not [init_x, init_y, dx, dy(, probe)]"
    if not isinstance(data["predictions"], dict):
        return "'predictions' is not an object"
    if not isinstance(data.get("settings", {}), dict):
        return "'settings' is not an object"
    for key, p in data["predictions"].items():
        post = p.get("posterior") if isinstance(p, dict) else None
        if not (isinstance(p, dict) and _numbers(p.get("bins"), (2,)) and isinstance(post, list)
                and len(post) == 5 and all(_numbers(r, (5,)) for r in post)):
            return f"prediction {key!r} is not {{bins: [x, y], posterior: 5 x 5}}"
    return None


__all__ = [
    "GOLDEN_FORMAT_VERSION",
    "PROBE_NUDGE",
    "RegressionReport",
    "effect_summary",
    "ok_trial_effects",
    "trial_effects",
    "compare_golden",
    "read_golden",
    "regression_predictions",
    "write_golden",
]
