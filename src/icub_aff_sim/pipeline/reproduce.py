"""The whole experiment in one call: imagination, campaign, learning, evaluation, report.

Every stage reuses what RUN already holds: the views when they were rendered for the
same shapes, views, seed and size (``views/imagination.json``); the trials, which the
campaign resumes; the trained networks, cached under ``models/`` by a fingerprint of
their training data. The report (``report/report.md`` with its figures) is written anew
each time from what is there. A stop (Ctrl-C, SIGTERM, SIGHUP) in any stage ends with
one line naming the stage, the stages done and the trials RUN holds.
"""

from __future__ import annotations

import json
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

from .. import __version__
from ..analysis.fidelity import fidelity, format_fidelity, spread_summary
from ..analysis.figures import effects_figure
from ..analysis.per_object import is_tool_dataset, write_per_object_report
from ..analysis.report import write_metrics
from ..analysis.tables import (
    DRAW_SUCCESS_DX,
    accuracy_table,
    draw_success,
    draw_table,
    selection_table,
)
from ..config import ExperimentConfig, load_config
from ..core.errors import DatasetError, Interrupted
from ..core.io import atomic_write_bytes, atomic_write_json, make_dirs, writing
from ..learning.experiments import Metrics
from ..models.catalog import ToolCatalog
from ..storage.published import check_real_path
from ..storage.rundir import RunDir, check_output_dir
from ..storage.schema import ok_trials
from . import signals
from .campaign import interrupted, prepare_run, run_campaign


@dataclass
class ReproduceSummary:
    out: Path
    stages: dict[str, str] = field(default_factory=dict)
    seconds: float = 0.0
    report: Path | None = None


def _imagination(config: ExperimentConfig, run: RunDir, catalog: ToolCatalog,
                 progress: bool) -> str:
    from .campaign import campaign_manipulators
    from .imagine import fingerprint, imagine, write_imagination

    shapes = list(dict.fromkeys(campaign_manipulators(config) + config.campaign.objects))
    views_dir = run.views_dir
    stamp = {"shapes": shapes, "views": config.views, "seed": config.seed,
             "size": list(config.image_size), "package_version": __version__,
             "simulator": fingerprint()}
    stamp_path = run.imagination_stamp
    if stamp_path.exists() and run.views_table.exists():
        try:
            if json.loads(stamp_path.read_text()) == stamp:
                return f"reused {len(shapes)} shapes x {config.views} views in {views_dir}"
        except (OSError, json.JSONDecodeError):  # unreadable: rendered again, and rewritten
            pass
    for folder in (views_dir, *(views_dir / s for s in shapes)):  # before rendering
        check_output_dir(folder)
    summary = imagine(shapes, config.views, size=config.image_size, seed=config.seed,
                      progress=progress, catalog=catalog)
    write_imagination(summary, views_dir)
    atomic_write_json(stamp_path, stamp)
    failed = f", {len(summary.failures)} failed (views/view_errors.csv)" if summary.failures else ""
    return f"rendered {len(shapes)} shapes x {config.views} views in {summary.seconds:.1f} s{failed}"


def _clips(run: RunDir, progress: bool) -> str:
    from .replay import CLIP_FPS, CLIP_SIZE, report_clips

    clips = report_clips(run, progress=progress)
    if not clips:
        return "no ok trial to show"
    reused = sum(c["reused"] for c in clips)
    matched = sum(bool(c["matches"]) for c in clips)
    return (f"{len(clips)} clips ({CLIP_SIZE[0]}x{CLIP_SIZE[1]}, {CLIP_FPS:g} fps GIF, "
            f"{reused} reused), replayed final position equal to the stored one in "
            f"{matched} of {len(clips)}")


def _clips_section(run: RunDir) -> list[str]:
    """The report's clips beside the effects figure: one GIF per manipulator."""
    try:
        clips = json.loads(run.clips_index.read_text())["clips"]
    except (OSError, json.JSONDecodeError, KeyError):
        return []
    if not clips:
        return []
    lines = ["", "One trial per manipulator, replayed from its seed (`icub-aff-sim replay RUN "
             "TRIAL_ID` makes a larger video of any trial):", "",
             "| " + " | ".join(c["manipulator"] for c in clips) + " |",
             "|" + "---|" * len(clips),
             "| " + " | ".join(f"![{c['trial_id']}]({_relative(run, run.clip(c['trial_id']))})"
                              for c in clips) + " |",
             "| " + " | ".join(f"`{c['trial_id']}`" + ("" if c["matches"] else " (replay MISMATCH)")
                              for c in clips) + " |"]
    return lines


def _relative(run: RunDir, path: Path) -> str:
    """``path`` as report.md links it (relative to RUN/report)."""
    return path.relative_to(run.report_dir).as_posix()


def _view_fidelity_section(run: RunDir) -> list[str]:
    """report.md lines: the views' descriptor means beside the published (none without views)."""
    from ..analysis.fidelity import (
        HAND_TOLERANCE,
        SD_TOLERANCE,
        format_view_fidelity,
        view_fidelity,
    )
    from ..storage.schema import read_views

    table = run.views_table
    if not table.exists():
        return []
    rows = view_fidelity(read_views(table))
    if not rows:
        return []
    return [
        "## The silhouettes against the real iCub's",
        "",
        "Descriptor means over each shape's views beside the published means and spreads "
        f"(docs/reference.md section 4); within tolerance: hands within {HAND_TOLERANCE} of the "
        f"published mean, tools and objects within {SD_TOLERANCE:g} published sd.",
        "",
        "```",
        format_view_fidelity(rows),
        "```",
        "",
    ]


def _spread_text(fid) -> str:
    """The spreads in one sentence: the median sim/real sd ratio per kind of manipulator."""
    parts = [f"{s.kind} {s.median:.2f} (dx {s.median_dx:.2f}, dy {s.median_dy:.2f}; {s.cells} cells)"
             for s in spread_summary(fid)]
    return ("Spread of the effects: median over cells and both axes of the simulated sd over "
            "the real robot's (1 = as varied as the robot; table's last columns): "
            + ("; ".join(parts) if parts else "no cell with two or more ok trials") + ".")


def write_report(out: RunDir | Path, config: ExperimentConfig, metrics: Metrics,
                 stages: dict[str, str], sections: list[str] | None = None) -> Path:
    """RUN/report/report.md with its figures; ``sections``: more Markdown lines, added
    after the draw table (the transfer to the real robot, say)."""
    run = out if isinstance(out, RunDir) else RunDir(out)
    make_dirs(run.report_dir)
    trials = run.trials()
    counts = {}
    for s in trials.column("status").to_pylist():
        counts[s] = counts.get(s, 0) + 1
    ok_rows = ok_trials(trials).to_pylist()
    effects_figure(ok_rows, run.effects_figure, title=f"{config.name}: {len(ok_rows)} ok trials")
    sheet = run.contact_sheet
    if sheet.exists():
        with writing(run.figure(sheet.name)):
            shutil.copyfile(sheet, run.figure(sheet.name))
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
        *_clips_section(run),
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
        *_view_fidelity_section(run),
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
        draw_table(success, metrics),
    ]
    if sections:
        text += ["", *sections]
    if metrics.not_available:
        text += ["", "## Not available", ""] + [f"- {k}: {v}" for k, v in metrics.not_available.items()]
    path = run.report
    atomic_write_bytes(path, ("\n".join(text) + "\n").encode())
    return path


def real_run(path: Path, out: RunDir) -> tuple[RunDir, str]:
    """The real robot's run for ``reproduce --real PATH``: PATH itself when it is a run
    directory (an imported one), else the published-format folder PATH imported into
    OUT/real (reused when it holds that same import)."""
    from ..storage.published import import_published, real_source

    path = Path(path)
    if real_source(path) == "run":
        return RunDir(path), f"real robot's run {path}"
    target = RunDir(out.imported_real)
    s = import_published(path, target.root)
    return target, (f"published dataset {path} imported into {target} ({s.hand_trials} hand, "
                    f"{s.tool_trials} tool trials)")


def _transfer_to_real(out: RunDir, real: Path, stages: dict[str, str]) -> list[str]:
    from ..analysis.figures import transfer_figure
    from ..analysis.report import transfer_section
    from ..learning.transfer import transfer_runs

    run, what = real_run(real, out)
    result = transfer_runs(out, run)
    atomic_write_json(out.transfer_report(run), result.to_json())
    figure = out.transfer_report(run).with_suffix(".png")
    transfer_figure(result, figure)
    stages["transfer"] = (f"{what}; trained here, tested there in {result.seconds:.1f} s "
                          f"({out.transfer_report(run)})")
    return transfer_section(result, _relative(out, figure)) + _yardstick(out, run, stages)


def _yardstick(out: RunDir, real: RunDir, stages: dict[str, str]) -> list[str]:
    """The tool views' yardstick against ``real``'s: report.md lines (none if a run lacks data)."""
    from ..analysis.report import view_yardstick_section, view_yardstick_summary
    from ..learning.view_swap import view_yardstick

    try:
        result = view_yardstick(out, real)
    except DatasetError as exc:
        stages["tool views against the robot's"] = f"not available: {exc}"
        return []
    stages["tool views against the robot's"] = view_yardstick_summary(result)
    return view_yardstick_section(result)


def _tool_benchmark(out: RunDir, metrics: Metrics, stages: dict[str, str]
                    ) -> tuple[Metrics, list[str] | None]:
    """The benchmark of a run's tool family added to ``metrics`` and its figures into
    RUN/report; the metrics and the report section's lines (None without a family)."""
    from ..analysis.figures import benchmark_scatter, family_sheet
    from ..analysis.report import tool_benchmark_section
    from ..learning.tool_benchmark import tool_benchmark
    from ..models.catalog import read_family

    bench = tool_benchmark(out)
    if bench is None:
        return metrics, None
    figures = {}
    if "draw" in bench.actions:
        family_sheet(bench, out.views, out.figure("family.png"))
        figures["sheet"] = "family.png"
    if bench.actions:
        benchmark_scatter(bench, out.figure("tool_benchmark.png"))
        figures["scatter"] = "tool_benchmark.png"
    rejected = [r for r in read_family(out.tools) if r["status"] != "accepted"]
    def auc(x: float | None) -> str:
        return "n/a" if x is None else f"{x:.2f}"

    summary = ", ".join(f"{a} AUC {auc(e.summary.auc)} (classic tools {auc(e.baseline_tool_trained.auc)})"
                        for a, e in bench.actions.items())
    stages["tool benchmark"] = (f"{bench.tools} family tools ({len(rejected)} candidates "
                                f"rejected) scored in {bench.seconds:.1f} s: {summary}")
    return metrics.with_tool_benchmark(bench), tool_benchmark_section(bench, rejected, **figures)


def reproduce(config_path: Path, out: Path, workers: int = 2, progress: bool = True,
              real: Path | None = None) -> ReproduceSummary:
    """Run every stage of the experiment of ``config_path`` into ``out``; with ``real``
    (the real robot's run, or the published dataset folder), also the transfer from
    this simulated run to it (report section "From simulation to the real robot")."""
    start = time.perf_counter()
    config = load_config(config_path)
    if real is not None:
        check_real_path(real)  # before any work
    run = RunDir(Path(out))
    summary = ReproduceSummary(run.root)
    at = ["imagination"]  # the stage running
    def say(signum: int) -> Interrupted:
        return interrupted(signum, config, run, _stopped_in(at[0]))

    with signals.said(say, again=True), run.lock("reproduce"):
        return _reproduce(config, run, workers, progress, start, real, summary, at)


#: The stages in their order (the transfer and the tool benchmark are parts of them).
STAGES = ("imagination", "campaign", "clips", "learning", "export", "report")


def _stopped_in(stage: str) -> str:
    """' in the clips stage (imagination and campaign done)': where reproduce stopped."""
    done = STAGES[: STAGES.index(stage)]
    return f" in the {stage} stage" + (f" ({', '.join(done)} done)" if done else "")


def _reproduce(config: ExperimentConfig, run: RunDir, workers: int, progress: bool,
               start: float, real: Path | None, summary: ReproduceSummary,
               at: list[str]) -> ReproduceSummary:
    from ..learning.experiments import evaluate_run
    from ..storage.published_export import export_published, export_published_2016

    stages = summary.stages
    # check (and claim) OUT first, so a foreign run is refused before anything renders
    catalog = prepare_run(run, config)
    stages["imagination"] = _imagination(config, run, catalog, progress)
    at[0] = "campaign"
    signals.check()  # between stages: a stop whose exception was swallowed ends here
    camp = run_campaign(config, run, workers=workers, progress=progress)
    counts = ", ".join(f"{k} {v}" for k, v in sorted(camp.counts.items())) or "all reused"
    stages["campaign"] = (f"{camp.ran} trials run in {camp.seconds:.1f} s, {camp.skipped} reused "
                          f"({counts})")
    at[0] = "clips"
    signals.check()
    stages["clips"] = _clips(run, progress)
    at[0] = "learning"
    signals.check()
    t = time.perf_counter()
    metrics = evaluate_run(run)
    stages["learning"] = (f"affordance rows: {metrics.rows.hand} hand, {metrics.rows.tool} "
                          f"tool; networks trained or reused and evaluated in {time.perf_counter() - t:.1f} s")
    metrics, bench = _tool_benchmark(run, metrics, stages)
    write_metrics(run, metrics)
    at[0] = "export"
    signals.check()
    exported = export_published(run, run.published_dir, overwrite=True)
    stages["export"] = (f"published plain-text format in {run.published_dir} "
                        f"({exported.hand_trials} hand, {exported.tool_trials} tool trials)")
    tool_dataset = is_tool_dataset(config.campaign.manipulators)  # read object by object
    if tool_dataset:  # and written in the 2016 dataset's layout
        exported = export_published_2016(run, run.published2016_dir, overwrite=True)
        stages["export"] += f"; the 2016 layout in {run.published2016_dir} ({exported.tool_trials} trials)"
    at[0] = "report"
    signals.check()
    sections = _transfer_to_real(run, real, stages) if real is not None else None
    if tool_dataset:  # the 2016 design
        sections = (sections or []) + [""] + write_per_object_report(run, config.name)
    if bench is not None:
        sections = (sections or []) + [""] + bench
    summary.report = write_report(run, config, metrics, stages, sections)
    summary.seconds = time.perf_counter() - start
    return summary
