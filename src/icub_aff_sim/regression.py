"""Golden files of predicted effect bins: write, compare, report what changed.

A golden file pins what the networks of a run predict for every manipulator x object
x action of its trials (bins and view-averaged posteriors); `icub-aff-sim regress`
compares a run with it, so a change of the simulator, the imagination or the learning
that moves a prediction is seen.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .atomic import atomic_write_bytes
from .config import LearningConfig
from .errors import DatasetError
from .evaluation import average_posterior
from .learning import learning_settings, query_views, run_learning_data, trained_network
from .network import AffordanceNetwork
from .vocabulary import ACTION_NAMES

GOLDEN_FORMAT_VERSION = 1


def regression_predictions(run_dir: Path, *, settings: LearningConfig | None = None,
                           network_args: dict | None = None, **overrides) -> dict:
    """Predicted effect bins and view-averaged posteriors for the fixed query set:
    every manipulator x object of the run's ok trials x every action, asked of the
    network trained on all hand rows and of the one trained on all tool rows (those the
    run has). Keys ``<network>/<manipulator>/<object>/<action>``. Learning settings as
    in learning.evaluate_run (the run's ``[learning]``, overridden by the arguments that
    are not None); a tool effect noise is recorded only when it is not 0, so golden files
    written before it was a setting stay valid."""
    cfg, _ = learning_settings(run_dir, settings, **overrides)
    network_args = cfg.network_args() if network_args is None else network_args
    data = run_learning_data(run_dir, cfg)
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
    recorded = {"hand_effect_noise": data.hand_effect_noise, "seed": data.seed,
                "network": AffordanceNetwork(**network_args).hyperparameters}
    if data.tool_effect_noise:
        recorded["tool_effect_noise"] = data.tool_effect_noise
    return {
        "format_version": GOLDEN_FORMAT_VERSION,
        "settings": recorded,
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
    "GOLDEN_FORMAT_VERSION",
    "compare_golden",
    "read_golden",
    "regression_predictions",
    "write_golden",
]
