"""The learning results as text: what `evaluate` and `transfer` print, metrics.json, and
the report.md sections of a transfer and of the tool benchmark."""

from __future__ import annotations

from pathlib import Path

from ..core.io import atomic_write_json
from ..learning.experiments import Metrics
from ..learning.tool_benchmark import ToolBenchmark
from ..learning.transfer import Transfer
from ..learning.view_swap import ACCURACY_TOLERANCE_POINTS, DRAW_TOLERANCE, ViewYardstick
from .tables import (
    accuracy_table,
    markdown_table,
    measured_success_table,
    misjudged_tools,
    pct,
    selection_table,
    tool_benchmark_table,
    tool_ranking_table,
    transfer_limits_tables,
    transfer_selection_table,
    transfer_table,
)


def metrics_text(metrics: Metrics) -> str:
    """Everything `icub-aff-sim evaluate` prints: accuracies, both selection tables and
    what was not available."""
    rows, s = metrics.rows, metrics.settings
    parts = [
        f"Run {metrics.run}: {rows.hand} hand rows, {rows.tool} tool rows "
        f"(hand effect noise {s.hand_effect_noise:g} m, seed {s.seed}, "
        f"train fraction {s.train_fraction:g}).",
        "",
        "Effect prediction accuracy",
        "",
        accuracy_table(metrics),
        "",
        "Tool selection, strict criterion (two vs three); HT = trained on hands, "
        "TT = trained on tools",
        "",
        selection_table(metrics, "strict"),
        "",
        "Tool selection, generous criterion (two vs two)",
        "",
        selection_table(metrics, "generous"),
    ]
    if metrics.measured_success:
        parts += ["", "Measured success: the fraction of ok trials whose effect reached the strict "
                  "criterion's bins in the action's direction (draw dx >= +2.5 cm, push "
                  "dx < -2.5 cm, tapFromRight dy < -2.5 cm, tapFromLeft dy >= +2.5 cm)", "",
                  measured_success_table(metrics.measured_success)]
    if metrics.not_available:
        parts += ["", "Not available:"]
        parts += [f"- {k}: {v}" for k, v in metrics.not_available.items()]
    return "\n".join(parts)


def write_metrics(run_dir, metrics: Metrics) -> Path:
    """Write RUN/report/metrics.json atomically (``run_dir``: a RunDir or its path)."""
    from ..storage.rundir import RunDir

    path = (run_dir if isinstance(run_dir, RunDir) else RunDir(run_dir)).metrics
    atomic_write_json(path, metrics.to_json())
    return path


def transfer_text(result: Transfer) -> str:
    """Everything `icub-aff-sim transfer` prints."""
    a, b, s = result.train_rows, result.test_rows, result.settings
    parts = [
        f"Trained on {result.train} ({a.hand} hand, {a.tool} tool rows), tested on "
        f"{result.test} ({b.hand} hand, {b.tool} tool rows); hand effect noise "
        f"{s.hand_effect_noise:g} m, seed {s.seed}.",
        "",
        "Effect prediction accuracy (per axis), A = the train run, B = the test run "
        "(B's networks trained and tested on all its rows)",
        "",
        transfer_table(result),
        "",
        "Tool selection (strict criterion) on B's tool and object views",
        "",
        transfer_selection_table(result),
    ]
    limits = transfer_limits_tables(result)
    if limits:
        parts += ["", "What limits it: the share of each B manipulator's views in the component "
                  "cells of each A hand posture (to A's hand-trained network; 1 = the same "
                  "cells), then the overlap of A's and B's effect bins per cell (1 = the same "
                  "distribution)", "", limits]
    if result.not_available:
        parts += ["", "Not available:"]
        parts += [f"- {k}: {v}" for k, v in result.not_available.items()]
    return "\n".join(parts)


def transfer_section(result: Transfer, figure: str | None = None) -> list[str]:
    """The report.md section "From simulation to the real robot": the transfer of this
    (simulated) run's networks to the real robot's run, with the baselines and a figure."""
    lines = ["## From simulation to the real robot", "",
             f"The networks trained on this run's simulated trials and views, asked about the "
             f"real iCub's trials (`{result.test}`, with the real views); beside them the "
             "action-only baseline trained on the same simulated rows, and the networks "
             "trained on the real robot's own rows (all rows, tested on the same rows).", "",
             transfer_table(result, "sim", "real"), ""]
    ht, ref = result.pairs.get("hand_tool"), result.references.get("hand_tool")
    if ht is not None:
        verdict = "above" if ht.accuracy > ht.baseline_action_only else "not above"
        ref_text = "" if ref is None else (f"; the real-hand-trained network reaches "
                                           f"{pct(ref.accuracy)}")
        lines += [f"Sim hands -> real tools: {pct(ht.accuracy)}, {verdict} the action-only "
                  f"guess from the same simulated rows ({pct(ht.baseline_action_only)})"
                  f"{ref_text}.", ""]
    lines += ["Tool selection (strict criterion) on the real tool and object views, beside the "
              "real robot's measured success:", "",
              transfer_selection_table(result, "sim", "real"), ""]
    limits = transfer_limits_tables(result, "sim", "real")
    if limits:
        lines += ["What limits it. First, how the sim-hand-trained network sees the real "
                  "manipulators: the share of each one's views that fall in the same "
                  "component cells as each simulated hand posture's (1 = seen as that "
                  "posture). Then, cell by cell, the overlap of the simulated and the real "
                  "effect-bin distributions, dx / dy (1 = the same).", "", limits, ""]
    if figure:
        lines += ["Per action, the effect bins the sim-hand-trained network predicts for the real "
                  "tool trials (argmax per axis) beside the bins the real robot observed:", "",
                  f"![sim to real]({figure})", ""]
    if result.not_available:
        lines += ["Not available: " + "; ".join(f"{k}: {v}" for k, v in
                                                 result.not_available.items()) + ".", ""]
    return lines


def tool_benchmark_section(bench: ToolBenchmark, rejected: list[dict] | None = None,
                           sheet: str | None = None, scatter: str | None = None) -> list[str]:
    """The report section "Tools the robot never saw" (Markdown lines)."""
    n = len(next(iter(bench.actions.values())).tools) if bench.actions else 0
    text = ["## Tools the robot never saw: the generated family", "",
            f"{n} generated tools, each tried in simulation (measured success: the share of its "
            "ok trials whose effect reached the action's strict bins) and scored, never having "
            "been tried, by the network trained on every hand trial (strict criterion over "
            "every view of the tool x every object view), beside the network trained on the "
            "stick, rake and hook (the baseline the paper would have had). AUC: how well the "
            "score tells the tools that succeed (success >= 0.5) from the others.", "",
            tool_benchmark_table(bench)]
    if scatter:
        text += ["", f"![score against success]({scatter})"]
    if sheet:
        text += ["", f"![the family]({sheet})"]
    if "draw" in bench.actions:
        wrong = misjudged_tools(bench.actions["draw"])
        text += ["", "### Draw, tool by tool", "",
                 "Misjudged (with k tools succeeding: those among the k best scored that "
                 "failed, and the succeeding ones scored below them; ties broken by name): "
                 f"{', '.join(f'{k} ({v})' for k, v in wrong.items()) or 'none'}.", "",
                 tool_ranking_table(bench, "draw")]
    if rejected:
        text += ["", "### Rejected at generation (not run)", ""]
        text += [f"- candidate {r['candidate']} ({r['head']} head, shaft "
                 f"{float(r['shaft_length']) * 100:.1f} cm): {r['reason']}" for r in rejected]
    return text


def _yardstick_lines(result: ViewYardstick) -> list[str]:
    """The yardstick's table and its accuracy line (report.md and `fidelity` alike)."""
    ours, theirs = result.selection["ours"], result.selection["robot_views"]
    rows = []
    for action in ours:
        for tool in result.tools:
            gap = ours[action][tool] - theirs[action][tool]
            mark = "" if action != "draw" else (" (within)" if abs(gap) <= DRAW_TOLERANCE
                                                else " (OUTSIDE)")
            rows.append((action, tool, f"{ours[action][tool]:.2f}", f"{theirs[action][tool]:.2f}",
                         f"{gap:+.3f}{mark}"))
    acc = result.accuracy_hand_tool
    verdict = "within" if result.accuracy_gap <= ACCURACY_TOLERANCE_POINTS else "OUTSIDE"
    seeds = ", ".join(map(str, result.seeds))
    return [f"The hand-trained network on the trials of `{result.run}`, with its own tool views "
            f"(ours) and with the real robot's (`{result.real}`) swapped in for them, hands and "
            f"objects kept; strict selection, mean over learning seeds {seeds}. Our views stand "
            f"in for the robot's when each tool's draw selection is within {DRAW_TOLERANCE:g} "
            f"and the accuracy within {ACCURACY_TOLERANCE_POINTS:g} points.", "",
            markdown_table(("action", "tool", "our views", "robot's views", "ours - robot's"), rows),
            "", f"Hand-trained accuracy on the tool rows: ours {pct(acc['ours'])}, with the "
            f"robot's views {pct(acc['robot_views'])} ({result.accuracy_gap:.1f} points apart, "
            f"{verdict}).",
            "", "Our views " + ("make the network choose as the robot's do." if result.within
                                else "do not yet make the network choose as the robot's do.")]


def view_yardstick_text(result: ViewYardstick) -> str:
    """What `icub-aff-sim fidelity RUN --against-views REAL` prints."""
    return "\n".join(["Tool views against the robot's", "", *_yardstick_lines(result)])


def view_yardstick_summary(result: ViewYardstick) -> str:
    """The yardstick in one line (reproduce's stages): each tool's draw selection, ours
    against the robot views', and the accuracies."""
    acc = result.accuracy_hand_tool
    draws = ", ".join(f"{t} draw {result.selection['ours']['draw'][t]:.2f} against "
                      f"{result.selection['robot_views']['draw'][t]:.2f}" for t in result.tools)
    return (f"{draws}; HT accuracy on tools {pct(acc['ours'])} against {pct(acc['robot_views'])} "
            f"(learning seeds {', '.join(map(str, result.seeds))})")


def view_yardstick_section(result: ViewYardstick) -> list[str]:
    """The report.md section "Our tool views against the robot's" (Markdown lines); the
    measured draw success stays beside the selection in the draw section."""
    return ["## Our tool views against the robot's", "", *_yardstick_lines(result), ""]


__all__ = ["metrics_text", "view_yardstick_section", "view_yardstick_summary",
           "view_yardstick_text", "tool_benchmark_section", "transfer_section", "transfer_text",
           "write_metrics"]
