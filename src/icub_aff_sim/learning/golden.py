"""Golden files of predicted effect bins: write, compare, report what changed.

A golden file pins what the networks of a run predict for every manipulator x object
x action of its trials (bins and view-averaged posteriors) and the effects behind them
(each cell's count, mean and sd of dx and dy); `icub-aff-sim regress` compares a run
with it, so a change of the simulator, the imagination or the learning that moves a
prediction is seen.

Numerical noise is told from a change by the trials themselves. A trial's contacts
amplify a last-bit difference (another CPU's kernels, a 1e-9 m nudge of the object)
into centimetres, so such trials scatter about the golden ones with no preferred
direction, and the network trained on them predicts a few bins differently. Where the
trials are the same bit for bit, every moved prediction is a change (of the views or
the learning). Where they differ, each trial is paired with the golden trial of the
same id (the same seed, hence the same placement), and each group of trials (all, and
per action, manipulator and object) is judged two ways, at a family-wise false alarm
rate of 1 % (Bonferroni):

- direction: Wilcoxon's signed-rank test of the differences along the cell's mean
  motion (further or shorter) and across it: noise has no preferred direction, a
  longer draw does;
- reach: the golden file knows which of its trials do not amplify numerical noise (its
  noise probe, written with the golden file: each trial simulated again with its
  object nudged by :data:`PROBE_NUDGE`); noise moves few of them, a change of the
  physics (a heavier object) moves many, whatever their direction.

Moved predictions count only when the effects changed. Golden files whose trials
cannot be paired (another seed) fall back to each cell's mean in units of its
sampling error (:data:`CELL_Z`, :data:`GROUP_Z`).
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
from .experiments import learning_settings, query_views, run_learning_data, trained_network
from .metrics import average_posterior
from .network import AffordanceNetwork

GOLDEN_FORMAT_VERSION = 2
#: Golden files this version reads (1: predictions only, compared as they are).
READABLE_VERSIONS = (1, 2)
#: A cell's mean moved when |z| exceeds this: 96 cell-axis tests of the paper config at
#: a family-wise false alarm rate under 1 % (Bonferroni, two-sided: 3.9).
CELL_Z = 4.0
#: A group's pooled Z (per action, manipulator, object and axis: 24 tests on the paper
#: config) beyond this is a change: 1 % family-wise (Bonferroni, two-sided: 3.48).
GROUP_Z = 3.5
#: Smallest standard error of a cell's mean [m]: a cell that never moves (draws that
#: miss) has sd 0, and a 1 mm displacement is not an effect anyone reads (the effect
#: bins are 2.5-3.5 cm wide).
SE_FLOOR = 0.001
#: Paired trials whose effects differ by less than this [m] count as the same trial (the
#: signed-rank test drops them): 0.1 mm is far below anything an effect bin reads.
SAME_TRIAL = 1e-4
#: Paired trials are the same trial's when their initial positions (drawn from the seed
#: alone, before any physics) agree within this [m].
SAME_PLACEMENT = 1e-6
#: Family-wise false alarm rate of the paired tests (all of a comparison's groups).
FAMILY_ALPHA = 0.01
#: The nudge of the noise probe [m]: every ok trial of the golden run simulated again with
#: its object placed this much further in x and nearer in y, as the last bits of another CPU's
#: kernels would place it (measured on the paper run: the same shares of trials move, by
#: the same centimetres, as under OpenBLAS's and libm's own kernels).
PROBE_NUDGE = 1e-9
#: A golden trial is *stable* when the probe's nudge moved its effect less than this [m]:
#: it does not amplify numerical noise.
STABLE = 1e-9
#: Share of stable trials that another CPU's kernels still move by SAME_TRIAL or more
#: (paper run, two probes: 3 of 136 and 3 of 148, about 2 %), doubled for margin: a
#: group's stable trials moving beyond it (one-sided binomial test) is a change, as a
#: 20 % heavier pear moves 58 of the 148 (58 of the pear's 65).
NOISE_MOVES_STABLE = 0.05


def regression_predictions(run_dir: Path, *, settings: LearningConfig | None = None,
                           network_args: dict | None = None,
                           probe: dict[str, float] | None = None, **overrides) -> dict:
    """Predicted effect bins and view-averaged posteriors for the fixed query set:
    every manipulator x object of the run's ok trials x every action, asked of the
    network trained on all hand rows and of the one trained on all tool rows (those the
    run has). Keys ``<network>/<manipulator>/<object>/<action>``. Learning settings as
    in learning.evaluate_run (the run's ``[learning]``, overridden by the arguments that
    are not None); a tool effect noise is recorded only when it is not 0, so golden files
    written before it was a setting stay valid."""
    from ..storage.rundir import as_run

    run = as_run(run_dir)  # one RunDir: the trials table is read once for all below
    cfg, _ = learning_settings(run, settings, **overrides)
    network_args = cfg.network_args() if network_args is None else network_args
    data = run_learning_data(run, cfg)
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


def signed_rank_z(d: np.ndarray) -> float:
    """Wilcoxon's signed-rank statistic of the differences ``d`` as a z score (normal
    approximation, average ranks for ties); 0 for none."""
    d = d[np.abs(d) >= SAME_TRIAL]
    n = len(d)
    if n == 0:
        return 0.0
    order = np.argsort(np.abs(d), kind="stable")
    ranks = np.empty(n)
    ranks[order] = np.arange(1, n + 1)
    a = np.abs(d)
    for v in np.unique(a):  # ties share their average rank
        tie = a == v
        if tie.sum() > 1:
            ranks[tie] = ranks[tie].mean()
    w = ranks[d > 0].sum()
    mean, var = n * (n + 1) / 4, n * (n + 1) * (2 * n + 1) / 24
    return float((w - mean) / np.sqrt(var))


def _paired_shifts(current: dict, golden: dict, cells: dict) -> tuple[list[str], float] | None:
    """Groups whose paired trials moved beyond numerical noise (see the module docstring);
    also the strongest group's statistic over its threshold. None when the trials cannot
    be paired (other placements: another seed or noise config). ``cells``: the golden
    file's effect summary (each cell's mean gives its trials' direction of motion)."""
    from scipy.stats import binom, norm

    common = sorted(set(current) & set(golden))
    if not common:
        return None
    c = np.asarray([current[t][:4] for t in common])
    g = np.asarray([golden[t][:4] for t in common])
    if np.abs(c[:, :2] - g[:, :2]).max() > SAME_PLACEMENT:
        return None
    probe = np.asarray([golden[t][4] if len(golden[t]) > 4 else np.nan for t in common])
    d = c[:, 2:] - g[:, 2:]
    # each trial's difference along its cell's mean motion (further / shorter) and across it
    along, across = np.empty(len(common)), np.empty(len(common))
    groups: dict[str, list[int]] = {"all trials": []}
    for i, t in enumerate(common):
        m, o, a, _ = t.rsplit("-", 3)  # a generated tool's name may hold "-"
        mean = np.asarray(cells.get(f"{m}/{o}/{a}", {}).get("mean", [1.0, 0.0]), dtype=float)
        u = mean / np.linalg.norm(mean) if np.linalg.norm(mean) > SE_FLOOR else np.array([1.0, 0.0])
        along[i], across[i] = d[i] @ u, d[i] @ (-u[1], u[0])
        for name in ("all trials", f"action {a}", f"manipulator {m}", f"object {o}"):
            groups.setdefault(name, []).append(i)
    moved = np.abs(d).max(axis=1) >= SAME_TRIAL
    stable = probe < STABLE  # nan (no probe) is not stable
    with_probe = bool(np.isfinite(probe).any())
    tests = len(groups) * (3 if with_probe else 2)
    z_crit = float(norm.isf(FAMILY_ALPHA / (2 * tests)))
    lines, worst = [], 0.0
    for name, idx in groups.items():
        for label, values in (("further", along), ("sideways", across)):
            z = signed_rank_z(values[idx])
            worst = max(worst, abs(z) / z_crit)
            if abs(z) > z_crit:
                shift = values[idx][moved[idx]]
                lines.append(f"effects of {name}: {len(shift)} of {len(idx)} paired trials moved "
                             f"{label} by {np.median(shift) * 100:+.2f} cm at the median "
                             f"(signed-rank z {z:+.1f}, beyond {z_crit:.1f})")
        n = int(stable[idx].sum())
        if n:
            k = int((stable[idx] & moved[idx]).sum())
            p = float(binom.sf(k - 1, n, NOISE_MOVES_STABLE))
            worst = max(worst, float(norm.isf(max(p, 1e-300))) / z_crit if k else 0.0)
            if p < FAMILY_ALPHA / tests:
                lines.append(f"effects of {name}: {k} of its {n} trials that do not amplify "
                             f"numerical noise moved by {SAME_TRIAL * 1000:g} mm or more "
                             f"(noise moves at most {NOISE_MOVES_STABLE:.0%}; p {p:.1e})")
    for t in sorted(set(current) ^ set(golden)):
        lines.append(f"trial {t}: {'no longer' if t in golden else 'now'} ok")
    return lines, worst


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


def _effect_shifts(current: dict, golden: dict) -> tuple[list[str], float]:
    """Cells and groups whose mean moved beyond their sampling error; also the largest |z|."""
    z: dict[tuple[str, int], float] = {}
    lines = []
    for key in sorted(set(current) & set(golden)):
        c, g = current[key], golden[key]
        for axis in (0, 1):
            se2 = (g["sd"][axis] ** 2 / max(g["n"], 1) + c["sd"][axis] ** 2 / max(c["n"], 1)
                   + SE_FLOOR**2)
            z[key, axis] = (c["mean"][axis] - g["mean"][axis]) / np.sqrt(se2)
            if abs(z[key, axis]) > CELL_Z:
                lines.append(f"effects {key} d{'xy'[axis]}: mean {g['mean'][axis] * 100:+.1f} -> "
                             f"{c['mean'][axis] * 100:+.1f} cm (z {z[key, axis]:+.1f}, beyond "
                             f"{CELL_Z:g})")
    groups: dict[tuple[str, int], list[float]] = {}
    for (key, axis), value in z.items():
        m, o, a = key.split("/")
        for name in (f"action {a}", f"manipulator {m}", f"object {o}"):
            groups.setdefault((name, axis), []).append(value)
    for (name, axis), values in sorted(groups.items()):
        pooled = float(np.sum(values) / np.sqrt(len(values)))
        if abs(pooled) > GROUP_Z:
            lines.append(f"effects of {name} d{'xy'[axis]}: pooled Z {pooled:+.1f} over "
                         f"{len(values)} cells (beyond {GROUP_Z:g})")
    for key in sorted(set(current) ^ set(golden)):
        lines.append(f"effects {key}: cell {'gone' if key in golden else 'new'}")
    worst = max((abs(v) for v in z.values()), default=0.0)
    return lines, worst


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
                paired = _paired_shifts(current["trials"], golden["trials"], golden["effects"])
            if paired is not None:
                shifts, worst = paired
                yardstick = (f"paired with the golden trials, the strongest group at "
                             f"{worst:.2f} of its threshold")
            else:
                shifts, worst = _effect_shifts(current["effects"], golden["effects"])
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
    "CELL_Z",
    "GOLDEN_FORMAT_VERSION",
    "GROUP_Z",
    "RegressionReport",
    "effect_summary",
    "signed_rank_z",
    "trial_effects",
    "compare_golden",
    "read_golden",
    "regression_predictions",
    "write_golden",
]
