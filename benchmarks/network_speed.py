"""Affordance network speed: train and evaluate on ~42,000 rows, and our posterior path
against pgmpy's own.

On one synthetic hand-like set the size of the published one (245 trials x 15/15/13
hand views x 12 object views = 42,135 rows) it measures, in one process:

- train: AffordanceNetwork.fit (z-score, PCA, median bins, pgmpy DiscreteMLE);
- evaluate: accuracy of all 42k rows (features -> evidence -> posteriors -> argmax);
- posteriors of all rows by our path (the fitted CPDs, all rows at once), by asking
  pgmpy's VariableElimination once per distinct evidence row, by pgmpy's own
  ``DiscreteBayesianNetwork.predict`` (MAP of EffectX, EffectY), and by
  VariableElimination once per row (timed on a sample, scaled to all rows);
- ``evaluate_run`` end to end on a run directory holding those trials (cold: expand,
  train 3 networks; warm: everything reused from RUN).

Answers are asserted equal across paths. Aims: ours >= 10x faster than pgmpy's predict
and than VariableElimination per row; evaluate on 42k rows < 2 s.
Run: ``python benchmarks/network_speed.py [--per-row-sample 300]``. About 30 s on 2 cores
(the VariableElimination sample costs most: ``--per-row-sample 20`` for a quick look).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
import warnings
from pathlib import Path

os.environ.setdefault("TQDM_DISABLE", "1")  # pgmpy's predict draws a progress bar

import numpy as np  # noqa: E402

from icub_aff_sim.core.names import ACTION_NAMES, DESCRIPTORS, Action  # noqa: E402
from icub_aff_sim.learning.experiments import evaluate_run  # noqa: E402
from icub_aff_sim.learning.metrics import accuracy, pair_views  # noqa: E402
from icub_aff_sim.learning.network import AffordanceNetwork  # noqa: E402
from icub_aff_sim.learning.rows import AffordanceRows  # noqa: E402
from icub_aff_sim.storage.schema import trials_table, views_table, write_part  # noqa: E402
from icub_aff_sim.storage.tables import write_views  # noqa: E402

HAND_VIEWS = {"straight": 15, "arched": 15, "bent": 13}
OBJECT_VIEWS = {"pear": 12, "ylego": 12}
TRIALS = 245
SEED = 0
# mean draw dx per hand [m]: only the curved hands pull the object toward the robot
DRAW_DX = {"straight": -0.003, "arched": 0.04, "bent": 0.045}
ACTION_DXY = {"tapFromRight": (0.0, -0.11), "tapFromLeft": (0.0, 0.10), "push": (-0.10, 0.0)}


def make_views(rng: np.random.Generator) -> dict[str, np.ndarray]:
    """(n, 13) descriptors per shape: a prototype per shape plus per-view noise."""
    out = {}
    for shape, n in {**HAND_VIEWS, **OBJECT_VIEWS}.items():
        base = rng.uniform(0.1, 0.9, 13)
        views = base + rng.normal(0, 0.03, (n, 13))
        views[:, DESCRIPTORS.index("convexity_defects")] = 0.0
        out[shape] = views
    return out


def make_trials(rng: np.random.Generator) -> list[dict]:
    cells = [(m, o, a) for m in HAND_VIEWS for o in OBJECT_VIEWS for a in ACTION_NAMES]
    rows = []
    for i in range(TRIALS):
        m, o, a = cells[i % len(cells)]
        mx, my = (DRAW_DX[m], 0.0) if a == "draw" else ACTION_DXY[a]
        dx, dy = mx + rng.normal(0, 0.02), my + rng.normal(0, 0.02)
        x0, y0 = rng.uniform(-0.5, -0.27), rng.uniform(-0.3, -0.02)
        rows.append({"trial_id": f"bench-{i:04d}", "manipulator": m, "object": o, "action": a,
                     "repetition": i // len(cells), "seed": i, "status": "ok", "reason": "",
                     "init_x": x0, "init_y": y0, "final_x": x0 + dx, "final_y": y0 + dy,
                     "dx": dx, "dy": dy, "touched": True, "object_yaw": 0.0, "friction": 0.5,
                     "mass": 0.1, "sim_time": 3.0})
    return rows


def expand(trials: list[dict], views: dict[str, np.ndarray], rng) -> AffordanceRows:
    keep = [i for i, d in enumerate(DESCRIPTORS) if d != "convexity_defects"]
    blocks = []
    for t in trials:
        h, o = pair_views(views[t["manipulator"]][:, keep], views[t["object"]][:, keep])
        e = np.tile([t["dx"], t["dy"]], (len(h), 1)) + rng.uniform(-0.02, 0.02, (len(h), 2))
        blocks.append((h, o, np.full(len(h), Action.parse(t["action"]).value), e))
    h, o, a, e = (np.concatenate(b) for b in zip(*blocks, strict=True))
    names = np.array([""] * len(a), dtype=object)
    return AffordanceRows(h, o, a, e, names, names)


def timed(fn, repeat: int = 1):
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--per-row-sample", type=int, default=300,
                        help="rows for the VariableElimination-per-row timing (default 300)")
    args = parser.parse_args()
    rng = np.random.default_rng(SEED)
    views, trials = make_views(rng), make_trials(rng)
    rows = expand(trials, views, rng)
    h, o, a, e = rows.arrays()
    print(f"{len(rows)} rows from {len(trials)} trials (the published hand set: 42,135 from 245)")

    t_import, _ = timed(lambda: __import__("sklearn.decomposition") and __import__("pgmpy.models"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        t_import_inf, _ = timed(lambda: __import__("pgmpy.inference"))
        import pandas as pd
        from pgmpy.inference import VariableElimination

    t_train, net = timed(lambda: AffordanceNetwork().fit(h, o, a, e), repeat=3)
    t_eval, acc = timed(lambda: accuracy(net, rows), repeat=5)
    t_ours, p_ours = timed(lambda: net.posteriors(h, o, a), repeat=5)
    t_distinct, p_distinct = timed(lambda: net.posteriors(h, o, a, engine="pgmpy"), repeat=3)
    assert np.abs(p_ours - p_distinct).max() < 1e-12, "our CPD path differs from pgmpy VE"

    ev = net.evidence(h, o, a)
    frame = pd.DataFrame({"Action": np.asarray(net.actions)[ev[:, 0]],
                          **{c: ev[:, 1 + j] for j, c in enumerate(net.component_nodes)}})
    bn = net.bayesian_network
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t_predict, pred = timed(lambda: bn.predict(frame, n_jobs=1), repeat=3)
    ours_bins = np.column_stack([p_ours.sum(2).argmax(1), p_ours.sum(1).argmax(1)])
    theirs = pred[["EffectX", "EffectY"]].to_numpy().astype(int)
    flat = p_ours.reshape(len(p_ours), -1)
    tie = (np.sort(flat, axis=1)[:, -1] - np.sort(flat, axis=1)[:, -2]) < 1e-12
    assert (ours_bins == theirs)[~tie].all(), "pgmpy predict disagrees with our argmax"

    sample = np.random.default_rng(1).choice(len(rows), args.per_row_sample, replace=False)
    infer = VariableElimination(bn)

    def per_row():
        out = []
        for row in ev[sample]:
            evidence = {"Action": int(net.actions[row[0]]),
                        **{c: int(v) for c, v in zip(net.component_nodes, row[1:], strict=True)}}
            f = infer.query(["EffectX", "EffectY"], evidence=evidence, joint=True,
                            show_progress=False)
            out.append(np.transpose(f.values, [f.variables.index("EffectX"),
                                               f.variables.index("EffectY")]))
        return np.asarray(out)

    t_sample, p_rows = timed(per_row)
    assert np.abs(p_rows - p_ours[sample]).max() < 1e-12, "VE per row differs"
    t_per_row = t_sample * len(rows) / len(sample)

    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        write_part(trials_table(trials), run / "trials" / "part-0000.parquet")
        write_views(views_table([{"shape": s, "view": i, **dict(zip(DESCRIPTORS, v, strict=True))}
                                 for s, vs in views.items() for i, v in enumerate(vs)]),
                    run / "views")
        t_cold, m = timed(lambda: evaluate_run(run))
        t_warm, _ = timed(lambda: evaluate_run(run), repeat=3)

    print(f"accuracy on all rows (train = test): {acc.per_axis:.3f} per axis, "
          f"{acc.both:.3f} both axes; evaluate_run hand 80/20: {m.accuracy['hand_hand']:.3f}\n")
    print(f"{'what':<70}{'seconds':>9}")
    lines = [
        ("import scikit-learn + pgmpy (once per process)", t_import + t_import_inf),
        (f"train on {len(rows)} rows (fit)", t_train),
        (f"evaluate {len(rows)} rows (accuracy: evidence, posteriors, argmax)", t_eval),
        ("  train + evaluate", t_train + t_eval),
        ("posteriors, ours (CPD columns, all rows at once)", t_ours),
        ("posteriors, pgmpy VariableElimination once per distinct row", t_distinct),
        ("MAP bins, pgmpy DiscreteBayesianNetwork.predict", t_predict),
        (f"posteriors, pgmpy VariableElimination per row ({len(sample)} timed, scaled)",
         t_per_row),
        ("evaluate_run end to end, cold (expand, train, write)", t_cold),
        ("evaluate_run end to end, warm (table and networks reused)", t_warm),
    ]
    for what, s in lines:
        print(f"{what:<70}{s:>9.3f}")
    print(f"\nspeed-up of our posterior path: {t_predict / t_ours:.0f}x pgmpy predict, "
          f"{t_per_row / t_ours:.0f}x VariableElimination per row, "
          f"{t_distinct / t_ours:.0f}x VariableElimination per distinct row "
          f"({len(np.unique(ev, axis=0))} distinct evidence rows); same answers asserted")
    print(f"aims: >= 10x pgmpy predict: {'met' if t_predict / t_ours >= 10 else 'NOT met'}; "
          f"evaluate 42k rows < 2 s: {'met' if t_eval < 2.0 else 'NOT met'}")


if __name__ == "__main__":
    main()
