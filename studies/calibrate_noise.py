"""Fit the robot's own noise to the real iCub's per-cell spreads, per kind of manipulator.

What it fits: one scale factor per kind of manipulator (hands, tools) that multiplies
that kind's noise magnitudes, which keep the proportions of SHAPES below (the physical
sources and their relative sizes, from the evidence in experiments/paper.toml). The
target is the median over cells and both axes of (sim sd / real sd) = 1 (section 8
of docs/reference.md; fidelity.spread_ratios), found by bisection on log(scale). The kinds do not
share a magnitude (hand trials read only the hand half of each pair, tool trials only
the tool half and the grasp), so each is fitted on its own manipulators' trials alone.
Every iteration also counts the cells whose means agree and the trial statuses (an
``unstable`` rate is reported, not hidden): a scale at which a cell's mean stops
agreeing counts as too large, and the fitted scale is the one closest to a median of 1
among those that kept every cell agreeing.

Campaigns cost CPU, so a fit runs one kind's 240 trials, not the paper's 480 (the same
trial ids and seeds as the paper campaign). It runs all 10 repetitions by default: fewer
bias the median ratio low (the tools' effects are a mixture of hits and near-misses, and
the sd of 4 or 6 draws of a mixture is usually below its sd: the same tool magnitudes gave
0.40 on 4 repetitions and 0.60 on 10, see the log), so ``--repetitions 4`` is for a quick
look, not a fit. Each evaluation is one line of JSON in ``--log`` (studies/calibrate_noise.log
by default). Each evaluation is a campaign of one kind's trials (``run_campaign`` into a
scratch run): 30 s to 4 min on a shared 2-core machine at 4-10 repetitions (the log's
``seconds``), so a fit of 5 iterations takes 5-20 min per kind.

Run:
    python studies/calibrate_noise.py --kind tools [--workers 2] [--iterations 5]
    python studies/calibrate_noise.py --sensitivity          # each source alone
    python studies/calibrate_noise.py --kind hands --scale 1  # evaluate, no fit

It prints the fitted magnitudes as [noise] lines for experiments/paper.toml.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import shutil
import tempfile
import time
from collections import Counter
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

from _runs import KINDS  # noqa: E402
from icub_aff_sim.analysis.fidelity import fidelity, spread_summary  # noqa: E402
from icub_aff_sim.config import load_config  # noqa: E402
from icub_aff_sim.pipeline.campaign import run_campaign  # noqa: E402
from icub_aff_sim.storage.tables import read_trials  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
#: The sources each kind's scale multiplies, at scale 1. A pair key means that kind's half.
SHAPES = {
    # the hands' shape: scale 1.41 (the fit of the log) gives experiments/paper.toml's values
    "hands": {"vision_sd": 0.01, "vision_lateral_sd": 0.01, "tracking_sd": 0.005, "finger_sd": 5.0},
    # the tools' shape (at scale 1, experiments/paper.toml's values): chosen among the
    # --set evaluations of the log as the one that kept every cell's mean agreeing with
    # the most spread; a wider vision error, yaw, a grasp roll or a compliant grasp made
    # the tool miss or give way and broke cells before they added spread. Not scaled:
    # grasp_slide_mean and tool_roll_extra (where the tool acts, from the config; the
    # log's last --set lines chose them with vision_sd 0.035)
    "tools": {"vision_sd": 0.035, "vision_lateral_sd": 0.006, "tracking_sd": 0.006,
              "speed_sd": 0.6, "grasp_yaw_sd": 8.0, "grasp_slide_sd": 0.02},
}
OUT: Path | None = None  # --out
PAIR = {"vision_sd", "vision_lateral_sd", "tracking_sd", "speed_sd"}


def noise_for(base, kind: str, magnitudes: dict[str, float]):
    """``base`` NoiseConfig with ``kind``'s magnitudes set (the other kind's kept)."""
    changes = {}
    for key, value in magnitudes.items():
        if key in PAIR:
            pair = list(getattr(base, key))
            pair[0 if kind == "hands" else 1] = value
            changes[key] = tuple(pair)
        else:
            changes[key] = value
    return dataclasses.replace(base, **changes)


def scaled(kind: str, scale: float) -> dict[str, float]:
    return {k: v * scale for k, v in SHAPES[kind].items()}


def kind_config(config, kind: str, noise, repetitions: int):
    """``config`` narrowed to ``kind``'s manipulators and ``repetitions``, with ``noise``:
    the same trial ids and seeds as the paper campaign's (a trial's seed is the experiment
    seed and its id), a subset of its trials."""
    campaign = dataclasses.replace(config.campaign, manipulators=KINDS[kind],
                                   repetitions=repetitions, tool_repetitions=None)
    return dataclasses.replace(config, campaign=campaign, noise=noise, tool_family=None)


def evaluate(config, kind: str, noise, repetitions: int, workers: int) -> dict:
    with tempfile.TemporaryDirectory(prefix="calibrate-noise-") as tmp:
        run = Path(tmp) / "run"
        start = time.perf_counter()
        run_campaign(kind_config(config, kind, noise, repetitions), run, workers=workers,
                     progress=False)
        seconds = time.perf_counter() - start
        table = read_trials(run)
        if OUT is not None:
            shutil.rmtree(OUT / "trials", ignore_errors=True)
            shutil.copytree(run / "trials", OUT / "trials")
    rows = table.to_pylist()
    fid = [r for r in fidelity(table) if r.cell[0] in KINDS[kind]]
    summary = {s.kind: s for s in spread_summary(fid)}[kind]
    have = [r for r in fid if r.agree is not None]
    return {
        "median": round(summary.median, 3), "median_dx": round(summary.median_dx, 3),
        "median_dy": round(summary.median_dy, 3),
        "agree": f"{sum(1 for r in have if r.agree)}/{len(have)}",
        "disagree": [list(r.cell) for r in have if not r.agree],
        "statuses": dict(Counter(r["status"] for r in rows)),
        "trials": len(rows), "seconds": round(seconds, 1),
    }


def log_line(path: Path, record: dict) -> None:
    with path.open("a") as f:
        f.write(json.dumps(record) + "\n")
    print(json.dumps(record), flush=True)


def toml_lines(noise) -> str:
    out = []
    for key in ("vision_sd", "vision_lateral_sd", "tracking_sd", "speed_sd", "finger_sd", "grasp_slide_sd", "grasp_yaw_sd",
                "grasp_tilt_sd", "grasp_roll_sd", "grasp_compliance", "grasp_slide_mean",
                "tool_roll_extra"):
        value = getattr(noise, key)
        text = f"[{value[0]:.4g}, {value[1]:.4g}]" if isinstance(value, tuple) else f"{value:.4g}"
        out.append(f"{key} = {text}")
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--config", type=Path, default=ROOT / "experiments" / "paper.toml")
    parser.add_argument("--kind", choices=[*KINDS, "both"], default="both")
    parser.add_argument("--repetitions", type=int, default=10)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--iterations", type=int, default=5)
    parser.add_argument("--low", type=float, default=0.25, help="lowest scale tried")
    parser.add_argument("--high", type=float, default=4.0, help="highest scale tried")
    parser.add_argument("--scale", type=float, default=None, help="evaluate this scale, no fit")
    parser.add_argument("--sensitivity", action="store_true",
                        help="each source alone at its SHAPES magnitude (no fit)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="evaluate the kind with these magnitudes (repeatable; no fit)")
    parser.add_argument("--out", type=Path, default=None,
                        help="also write the last evaluation's trials to OUT/trials (for `fidelity OUT`)")
    parser.add_argument("--log", type=Path, default=ROOT / "studies" / "calibrate_noise.log")
    args = parser.parse_args()
    global OUT
    OUT = args.out
    config = load_config(args.config)
    kinds = list(KINDS) if args.kind == "both" else [args.kind]
    # the sources of the fit start from zero: the config's own values of them are what we fit
    zero = noise_for(noise_for(config.noise, "hands", dict.fromkeys(SHAPES["hands"], 0.0)),
                     "tools", dict.fromkeys(SHAPES["tools"], 0.0))
    fitted = zero
    for kind in kinds:
        if args.sensitivity:
            for key in ["none", *SHAPES[kind]]:
                mags = {} if key == "none" else {key: SHAPES[kind][key]}
                result = evaluate(config, kind, noise_for(zero, kind, mags), args.repetitions,
                                  args.workers)
                log_line(args.log, {"mode": "sensitivity", "kind": kind, "source": key,
                                    "magnitudes": mags, "repetitions": args.repetitions, **result})
            continue
        if args.set:
            mags = {k: float(v) for k, v in (item.split("=", 1) for item in args.set)}
            result = evaluate(config, kind, noise_for(zero, kind, mags), args.repetitions, args.workers)
            log_line(args.log, {"mode": "evaluate", "kind": kind, "magnitudes": mags,
                                "repetitions": args.repetitions, **result})
            fitted = noise_for(fitted, kind, mags)
            continue
        if args.scale is not None:
            noise = noise_for(zero, kind, scaled(kind, args.scale))
            result = evaluate(config, kind, noise, args.repetitions, args.workers)
            log_line(args.log, {"mode": "evaluate", "kind": kind, "scale": args.scale,
                                "magnitudes": scaled(kind, args.scale),
                                "repetitions": args.repetitions, **result})
            fitted = noise_for(fitted, kind, scaled(kind, args.scale))
            continue
        lo, hi = math.log(args.low), math.log(args.high)
        best = None
        for it in range(args.iterations):
            scale = math.exp((lo + hi) / 2)
            noise = noise_for(zero, kind, scaled(kind, scale))
            result = evaluate(config, kind, noise, args.repetitions, args.workers)
            log_line(args.log, {"mode": "fit", "kind": kind, "iteration": it, "scale": round(scale, 4),
                                "magnitudes": scaled(kind, scale),
                                "repetitions": args.repetitions, **result})
            # the best scale keeps every cell's mean agreeing, and then is closest to 1
            keeps = not result["disagree"]
            score = (not keeps, abs(math.log(max(result["median"], 1e-6))))
            if best is None or score < best[2]:
                best = (scale, result["median"], score)
            if result["median"] < 1.0 and keeps:
                lo = math.log(scale)
            else:
                hi = math.log(scale)
        print(f"{kind}: fitted scale {best[0]:.3f} (median spread ratio {best[1]:.2f} "
              f"on {args.repetitions} repetitions)")
        fitted = noise_for(fitted, kind, scaled(kind, best[0]))
    if not args.sensitivity:
        print("[noise] lines for", args.config.name)
        print(toml_lines(fitted))


if __name__ == "__main__":
    main()
