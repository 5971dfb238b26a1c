"""Markdown tables of the learning results: accuracies, selection, success, a transfer,
the tool benchmark.

Each table reads a result's fields (learning.experiments.Metrics,
learning.transfer.Transfer, learning.tool_benchmark.ToolBenchmark) and returns text.
"""

from __future__ import annotations

from collections.abc import Sequence

from ..learning.experiments import Metrics
from ..learning.tool_benchmark import ActionBenchmark, ToolBenchmark
from ..learning.transfer import Transfer

EXPERIMENT_LABELS = {
    "hand_hand": "80% hand / 20% hand",
    "tool_tool": "80% tool / 20% tool",
    "hand_tool": "100% hand / 100% tool",
}
PAIR_LABELS = {"hand_hand": "hand -> hand", "hand_tool": "hand -> tool",
               "tool_hand": "tool -> hand", "tool_tool": "tool -> tool"}
_SELECTION_TOOLS = ("stick", "hook", "rake")


def pct(x: float | None) -> str:
    return "not available" if x is None else f"{100 * x:.1f}%"


def frac(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.2f}"


def _points(x: float | None, base: float | None) -> str:
    return "" if x is None or base is None else f"{100 * (x - base):+.1f}"


def markdown_table(header: Sequence[str], rows: Sequence[Sequence]) -> str:
    """A Markdown table of ``rows`` (cells formatted with str) under ``header``."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


# --- the evaluation of a run ----------------------------------------------------------

def accuracy_table(metrics: Metrics) -> str:
    """The effect prediction accuracies beside the paper's, as a Markdown table."""
    paper = metrics.paper_accuracy
    lines = [
        "| train / test | accuracy (per axis) | both axes | paper | action-only | gain | "
        "train rows | test rows |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, label in EXPERIMENT_LABELS.items():
        e = metrics.experiments.get(name)
        if e is None:
            lines.append(f"| {label} | not available | | {pct(paper[name])} | | | | |")
        else:
            base = e.baseline_action_only
            lines.append(f"| {label} | {pct(e.accuracy)} | {pct(e.accuracy_both_axes)} | "
                         f"{pct(paper[name])} | {pct(base)} | {_points(e.accuracy, base)} | "
                         f"{e.train_rows} | {e.test_rows} |")
    lines.append(f"\nChance: {pct(metrics.chance_per_axis)} per axis, "
                 f"{pct(metrics.chance_both_axes)} for both axes at once. Action-only: for each "
                 "action, the most frequent effect bin of the training rows on each axis, "
                 "whatever the shapes; gain: what the shapes add to it [points].")
    return "\n".join(lines)


def selection_table(metrics: Metrics, criterion: str = "strict") -> str:
    """Tool selection scores, hand-trained (HT) and tool-trained (TT), beside the paper's
    (the paper's are for the strict criterion only)."""
    table = metrics.selection if criterion == "strict" else metrics.selection_generous
    ht, tt = table.get("hand_tool"), table.get("tool_tool")
    paper = metrics.paper_selection
    head = "| action | tool | HT | TT |"
    rule = "|---|---|---|---|"
    if criterion == "strict":
        head, rule = head + " paper HT | paper TT |", rule + "---|---|"
    lines = [head, rule]
    for action in paper["hand_tool"]:
        for tool in _SELECTION_TOOLS:
            row = [action, tool,
                   frac(None if ht is None else ht[action].get(tool)),
                   frac(None if tt is None else tt[action].get(tool))]
            if criterion == "strict":
                row += [frac(paper["hand_tool"][action][tool]),
                        frac(paper["tool_tool"][action][tool])]
            lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def measured_success_table(success: dict[str, dict[str, float]]) -> str:
    """Measured success per action (rows) and manipulator (columns), as a Markdown table:
    the fraction of ok trials whose effect reached the strict criterion's bins."""
    manipulators = list(dict.fromkeys(m for by in success.values() for m in by))
    lines = ["| action | " + " | ".join(manipulators) + " |",
             "|---|" + "---|" * len(manipulators)]
    for action, by in success.items():
        lines.append(f"| {action} | " + " | ".join(frac(by.get(m)) for m in manipulators) + " |")
    return "\n".join(lines)


# --- a transfer between runs ------------------------------------------------------------

def transfer_table(result: Transfer, train_label: str = "A", test_label: str = "B") -> str:
    """Accuracies of a transfer (train_label's networks on test_label's rows) beside the
    action-only baselines and test_label's own networks, as a Markdown table."""
    rows = []
    for pair, label in PAIR_LABELS.items():
        p, r = result.pairs.get(pair), result.references.get(pair)
        if p is None and r is None:
            continue
        acc = None if p is None else p.accuracy
        base = None if p is None else p.baseline_action_only
        rows.append((label, pct(acc), "" if base is None else pct(base), _points(acc, base),
                     pct(None if r is None else r.accuracy),
                     pct(None if r is None else r.baseline_action_only),
                     (p or r).test_rows))
    return markdown_table(("train -> test", f"{train_label} network", f"{train_label} action-only",
                           "gain", f"{test_label} network", f"{test_label} action-only",
                           "test rows"), rows)


def transfer_selection_table(result: Transfer, train_label: str = "A",
                             test_label: str = "B") -> str:
    """Every action's tool selection (strict criterion) by train_label's hand-trained
    network and by test_label's, on test_label's tool views, beside test_label's measured
    success of each tool."""
    ours = result.selection.get("hand_tool")
    theirs = result.reference_selection.get("hand_tool")
    counts = result.success_counts
    rows = []
    for action in dict.fromkeys([*(ours or {}), *(theirs or {}), *counts]):
        tools = dict.fromkeys([*((ours or {}).get(action) or {}), *(counts.get(action) or {})])
        for tool in tools:
            c = (counts.get(action) or {}).get(tool)
            rows.append((action, tool, frac(None if ours is None else ours[action].get(tool)),
                         frac(None if theirs is None else theirs[action].get(tool)),
                         "no trials" if c is None else f"{c[0] / c[1]:.2f} ({c[0]}/{c[1]})"))
    return markdown_table(("action", "tool", f"{train_label} hand-trained",
                           f"{test_label} hand-trained", f"{test_label} measured success"), rows)


def transfer_limits_tables(result: Transfer, train_label: str = "A",
                           test_label: str = "B") -> str:
    """What limits a transfer, as two Markdown tables: how much each of test_label's
    manipulators falls in the component cells of each of train_label's hand postures (to
    train_label's hand-trained network), and the overlap of the two runs' effect bins
    per manipulator and action (x / y)."""
    parts = []
    looks = result.looks_like
    if looks:
        postures = list(next(iter(looks.values())))
        parts += [f"| {test_label} manipulator | " + " | ".join(
                      f"like {train_label} {p}" for p in postures) + " |",
                  "|---|" + "---|" * len(postures)]
        parts += [f"| {m} | " + " | ".join(f"{by[p]:.2f}" for p in postures) + " |"
                  for m, by in looks.items()]
    cells = result.effect_cells
    if cells:
        actions = list(dict.fromkeys(a for by in cells.values() for a in by))
        parts += ["", "| manipulator | " + " | ".join(f"{a} (x / y)" for a in actions) + " |",
                  "|---|" + "---|" * len(actions)]
        for m, by in cells.items():
            parts.append(f"| {m} | " + " | ".join(
                "" if a not in by else f"{by[a].overlap_x:.2f} / {by[a].overlap_y:.2f}"
                for a in actions) + " |")
    return "\n".join(parts).strip("\n")


# --- the tool benchmark ------------------------------------------------------------------

def misjudged_tools(entry: ActionBenchmark) -> dict[str, str]:
    """{tool: "scored high, failed" | "scored low, succeeded"} for one action of a
    tool benchmark: with k tools succeeding (measured success >= 0.5), the tools among the
    k best scored that failed, and the succeeding tools scored below them (the
    threshold-free cut the AUC summarises)."""
    tools = {n: t for n, t in entry.tools.items() if t.success is not None}
    k = sum(t.success >= 0.5 for t in tools.values())
    ranked = sorted(tools, key=lambda n: (-tools[n].score, n))
    top = set(ranked[:k])
    out = {}
    for n in ranked:
        good = tools[n].success >= 0.5
        if n in top and not good:
            out[n] = "scored high, failed"
        elif n not in top and good:
            out[n] = "scored low, succeeded"
    return out


def tool_benchmark_table(bench: ToolBenchmark) -> str:
    """Per action: AUC, Spearman and top-5 precision of the hand-trained network beside
    the network trained on the classic tools."""
    lines = ["| action | tools succeeding | AUC (hands) | AUC (classic tools) | Spearman (hands) | "
             "Spearman (classic tools) | top-5 precision (hands) | top-5 precision (classic tools) |",
             "|---|---|---|---|---|---|---|---|"]
    for a, entry in bench.actions.items():
        e, b = entry.summary, entry.baseline_tool_trained
        lines.append(f"| {a} | {e.tools_succeeding} of {e.tools_scored} | {frac(e.auc)} | "
                     f"{frac(b.auc)} | {frac(e.spearman)} | {frac(b.spearman)} | "
                     f"{frac(e.top5_precision)} | {frac(b.top5_precision)} |")
    return "\n".join(lines)


def tool_ranking_table(bench: ToolBenchmark, action: str = "draw") -> str:
    """Every family tool for one action, best hand-trained score first, with its
    parameters, measured success and whether the network misjudges it."""
    e = bench.actions[action]
    wrong = misjudged_tools(e)
    lines = ["| rank | tool | head | shaft [cm] | head [cm] | angle [deg] | drop [cm] | "
             "radius [mm] | success | score (hands) | score (classic tools) | misjudged |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    ranked = sorted(e.tools, key=lambda n: (-e.tools[n].score, n))
    for i, n in enumerate(ranked, start=1):
        t = e.tools[n]
        p = t.parameters
        head = p["head"]
        angle = f"{p['head_angle']:.0f}" if head == "angled" else ""
        drop = f"{p['blade_drop'] * 100:.1f}" if head == "rake" else ""
        length = f"{p['head_length'] * 100:.1f}" if head != "none" else ""
        lines.append(f"| {i} | {n} | {head} | {p['shaft_length'] * 100:.1f} | {length} | {angle} | "
                     f"{drop} | {p['radius'] * 1000:.1f} | {frac(t.success)} | "
                     f"{t.score:.2f} | {t.score_tool_trained:.2f} | {wrong.get(n, '')} |")
    return "\n".join(lines)


#: A draw succeeds when it brings the object at least this far toward the robot [m]:
#: the lower edge of the two "toward the robot" effect bins of the strict criterion.
DRAW_SUCCESS_DX = 0.025


def draw_success(trials) -> dict[str, dict]:
    """Per manipulator: the fraction of ok draw trials that moved the object >= 2.5 cm
    closer (learning.metrics.measured_success_counts, the draw row)."""
    from ..learning.metrics import measured_success_counts

    draws = measured_success_counts(trials).get("draw", {})
    return {m: {"trials": n, "successes": k, "rate": k / n} for m, (k, n) in draws.items()}


def draw_table(success: dict, metrics: Metrics) -> str:
    """Markdown: each tool's measured draw success beside its HT and TT selection scores."""
    ht = metrics.selection.get("hand_tool") or {}
    tt = metrics.selection.get("tool_tool") or {}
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


__all__ = [
    "DRAW_SUCCESS_DX",
    "draw_success",
    "draw_table",
    "EXPERIMENT_LABELS",
    "PAIR_LABELS",
    "accuracy_table",
    "frac",
    "markdown_table",
    "measured_success_table",
    "misjudged_tools",
    "pct",
    "selection_table",
    "tool_benchmark_table",
    "tool_ranking_table",
    "transfer_limits_tables",
    "transfer_selection_table",
    "transfer_table",
]
