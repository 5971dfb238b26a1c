"""The whole experiment in one call: imagination, campaign, learning, evaluation, report.

Every stage reuses what RUN already holds: the views when they were rendered for the
same shapes, views, seed and size (``views/imagination.json``); the trials, which the
campaign resumes; the trained networks, cached under ``models/`` by a fingerprint of
their training data. The report (``report/report.md`` with its figures) is written anew
each time from what is there.
"""

from __future__ import annotations

import json
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow.compute as pc

from . import __version__
from .campaign import prepare_run, run_campaign
from .config import ExperimentConfig, load_config
from .dataset import atomic_write_bytes, atomic_write_json, read_trials
from .fidelity import fidelity, format_fidelity, spread_summary
from .report import accuracy_table, effects_figure, selection_table, write_metrics

#: A draw succeeds when it brings the object at least this far toward the robot [m]:
#: the lower edge of the two "toward the robot" effect bins of the strict criterion.
DRAW_SUCCESS_DX = 0.025


@dataclass
class ReproduceSummary:
    out: Path
    stages: dict[str, str] = field(default_factory=dict)
    seconds: float = 0.0
    report: Path | None = None


def _imagination(config: ExperimentConfig, out: Path, progress: bool) -> str:
    from .imagination import imagine

    shapes = list(dict.fromkeys(config.campaign.manipulators + config.campaign.objects))
    views_dir = out / "views"
    stamp = {"shapes": shapes, "views": config.views, "seed": config.seed,
             "size": list(config.image_size), "package_version": __version__}
    stamp_path = views_dir / "imagination.json"
    if stamp_path.exists() and (views_dir / "views.parquet").exists():
        try:
            if json.loads(stamp_path.read_text()) == stamp:
                return f"reused {len(shapes)} shapes x {config.views} views in {views_dir}"
        except json.JSONDecodeError:
            pass
    summary = imagine(shapes, config.views, views_dir, size=config.image_size, seed=config.seed,
                      progress=progress)
    atomic_write_json(stamp_path, stamp)
    failed = f", {len(summary.failures)} failed (views/view_errors.csv)" if summary.failures else ""
    return f"rendered {len(shapes)} shapes x {config.views} views in {summary.seconds:.1f} s{failed}"


def draw_success(trials) -> dict[str, dict]:
    """Per manipulator: the fraction of ok draw trials that moved the object >= 2.5 cm closer."""
    ok = trials.filter(pc.and_(pc.equal(trials["status"], "ok"), pc.equal(trials["action"], "draw")))
    out: dict[str, dict] = {}
    for r in ok.to_pylist():
        d = out.setdefault(r["manipulator"], {"trials": 0, "successes": 0})
        d["trials"] += 1
        d["successes"] += int(r["dx"] >= DRAW_SUCCESS_DX)
    for d in out.values():
        d["rate"] = d["successes"] / d["trials"]
    return out


def _draw_table(success: dict, metrics: dict) -> str:
    ht = (metrics.get("selection") or {}).get("hand_tool") or {}
    tt = (metrics.get("selection") or {}).get("tool_tool") or {}
    lines = ["| tool | measured draw success (sim) | HT selection score | TT selection score |",
             "|---|---|---|---|"]
    for tool in ("stick", "hook", "rake"):
        s = success.get(tool)
        rate = "no draw trials" if s is None else f"{s['rate']:.2f} ({s['successes']}/{s['trials']})"
        h = (ht.get("draw") or {}).get(tool)
        t = (tt.get("draw") or {}).get(tool)
        lines.append(f"| {tool} | {rate} | {'n/a' if h is None else f'{h:.2f}'} | "
                     f"{'n/a' if t is None else f'{t:.2f}'} |")
    return "\n".join(lines)


def _spread_text(fid) -> str:
    """The spreads in one sentence: the median sim/real sd ratio per kind of manipulator."""
    parts = [f"{s.kind} {s.median:.2f} (dx {s.median_dx:.2f}, dy {s.median_dy:.2f}; {s.cells} cells)"
             for s in spread_summary(fid)]
    return ("Spread of the effects: median over cells and both axes of the simulated sd over "
            "the real robot's (1 = as varied as the robot; table's last columns): "
            + ("; ".join(parts) if parts else "no cell with two or more ok trials") + ".")


def write_report(out: Path, config: ExperimentConfig, metrics: dict, stages: dict[str, str]) -> Path:
    """RUN/report/report.md with its figures."""
    report = out / "report"
    report.mkdir(parents=True, exist_ok=True)
    trials = read_trials(out)
    counts = {}
    for s in trials.column("status").to_pylist():
        counts[s] = counts.get(s, 0) + 1
    ok_rows = trials.filter(pc.equal(trials["status"], "ok")).to_pylist()
    effects_figure(ok_rows, report / "effects.png", title=f"{config.name}: {len(ok_rows)} ok trials")
    sheet = out / "views" / "contact_sheet.png"
    if sheet.exists():
        shutil.copyfile(sheet, report / "contact_sheet.png")
    success = draw_success(trials)
    fid = fidelity(trials)
    have = [r for r in fid if r.agree is not None]
    text = [
        f"# {config.name}: the hand-to-tool affordance experiment, regenerated",
        "",
        f"icub-aff-sim {__version__}; config `{config.source}` (hash {config.digest()}); "
        f"{trials.num_rows} trials: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) + ".",
        "",
        "## Stages",
        "",
        *(f"- {name}: {what}" for name, what in stages.items()),
        "",
        "## Silhouettes (the paper's Figure 2)",
        "",
        "One row per shape, one column per view; crossed-out tiles are views that failed.",
        "",
        "![contact sheet](contact_sheet.png)",
        "",
        "## Effects (the paper's Figure 3)",
        "",
        "![effects](effects.png)",
        "",
        "## The simulator against the real iCub",
        "",
        f"{sum(1 for r in have if r.agree)} of {len(have)} cells agree (main-axis mean of the "
        "same sign and class as the real robot's; moving means |mean| >= 2.5 cm).",
        "",
        _spread_text(fid),
        "",
        "```",
        format_fidelity(fid),
        "```",
        "",
        "## Effect prediction",
        "",
        accuracy_table(metrics),
        "",
        "## Tool selection (strict criterion), beside the paper's",
        "",
        selection_table(metrics, "strict"),
        "",
        "Generous criterion:",
        "",
        selection_table(metrics, "generous"),
        "",
        "## Draw: what the simulator measured, what the networks select",
        "",
        f"A draw succeeds when it brings the object at least {DRAW_SUCCESS_DX * 100:.1f} cm "
        "closer to the robot (the strict criterion's bins).",
        "",
        _draw_table(success, metrics),
    ]
    if metrics.get("not_available"):
        text += ["", "## Not available", ""] + [f"- {k}: {v}" for k, v in metrics["not_available"].items()]
    path = report / "report.md"
    atomic_write_bytes(path, ("\n".join(text) + "\n").encode())
    return path


def reproduce(config_path: Path, out: Path, workers: int = 2, progress: bool = True) -> ReproduceSummary:
    """Run every stage of the experiment of ``config_path`` into ``out``."""
    from .evaluation import evaluate_run
    from .published import export_published

    start = time.perf_counter()
    config = load_config(config_path)
    out = Path(out)
    summary = ReproduceSummary(out)
    stages = summary.stages
    # check (and claim) OUT first, so a foreign run is refused before anything renders
    prepare_run(out, config)
    stages["imagination"] = _imagination(config, out, progress)
    camp = run_campaign(config, out, workers=workers, progress=progress)
    counts = ", ".join(f"{k} {v}" for k, v in sorted(camp.counts.items())) or "all reused"
    stages["campaign"] = (f"{camp.ran} trials run in {camp.seconds:.1f} s, {camp.skipped} reused "
                          f"({counts})")
    t = time.perf_counter()
    metrics = evaluate_run(out)
    write_metrics(out, metrics)
    stages["learning"] = (f"affordance rows: {metrics['rows']['hand']} hand, {metrics['rows']['tool']} "
                          f"tool; networks trained or reused and evaluated in {time.perf_counter() - t:.1f} s")
    exported = export_published(out, out / "published", overwrite=True)
    stages["export"] = (f"published plain-text format in {out / 'published'} "
                        f"({exported.hand_trials} hand, {exported.tool_trials} tool trials)")
    summary.report = write_report(out, config, metrics, stages)
    summary.seconds = time.perf_counter() - start
    return summary
