"""Figures for a person to look at: the contact sheet of silhouettes.

Knows nothing of how the data was made; takes masks and writes PNG.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import cv2
import numpy as np

from ..core.io import atomic_write_bytes, atomic_write_json

THUMB = (128, 96)  # (width, height) [px]
LABEL_W = 110  # [px]


def _crop(mask: np.ndarray, thumb: tuple[int, int], margin: float = 0.15) -> np.ndarray:
    """``mask`` cut to its foreground's box (plus ``margin``) at the thumbnail's aspect."""
    ys, xs = np.nonzero(mask)
    if not len(xs):
        return mask
    cx, cy = (xs.min() + xs.max()) / 2, (ys.min() + ys.max()) / 2
    half_w = max(xs.max() - xs.min() + 1, (ys.max() - ys.min() + 1) * thumb[0] / thumb[1]) * (0.5 + margin)
    half_h = half_w * thumb[1] / thumb[0]
    x0, x1 = int(round(cx - half_w)), int(round(cx + half_w))
    y0, y1 = int(round(cy - half_h)), int(round(cy + half_h))
    out = np.zeros((y1 - y0, x1 - x0), mask.dtype)
    sx0, sy0 = max(x0, 0), max(y0, 0)
    sx1, sy1 = min(x1, mask.shape[1]), min(y1, mask.shape[0])
    out[sy0 - y0 : sy1 - y0, sx0 - x0 : sx1 - x0] = mask[sy0:sy1, sx0:sx1]
    return out


def contact_sheet(
    masks: Mapping[str, Sequence[np.ndarray | None]], path: Path, thumb: tuple[int, int] = THUMB,
    crop: bool = False,
) -> Path:
    """One row of thumbnails per shape (label on the left); failed views drawn crossed out.
    With ``crop`` each tile shows its silhouette's box (the silhouettes' scale differs)."""
    w, h = thumb
    n = max((len(v) for v in masks.values()), default=1)
    rows = []
    for shape, views in masks.items():
        row = np.full((h, LABEL_W + n * (w + 2)), 255, np.uint8)
        cv2.putText(row, shape, (6, h // 2 + 6), cv2.FONT_HERSHEY_SIMPLEX, 0.6, 0, 1, cv2.LINE_AA)
        for i, mask in enumerate(views):
            x = LABEL_W + i * (w + 2)
            if mask is None:
                tile = np.full((h, w), 200, np.uint8)
                cv2.line(tile, (0, 0), (w - 1, h - 1), 90, 2)
                cv2.line(tile, (0, h - 1), (w - 1, 0), 90, 2)
            else:
                shown = _crop(mask, thumb) if crop else mask
                tile = 255 - cv2.resize(shown.astype(np.uint8) * 255, (w, h), interpolation=cv2.INTER_AREA)
            row[:, x : x + w] = tile
        rows.append(row)
        rows.append(np.full((2, row.shape[1]), 180, np.uint8))
    sheet = np.vstack(rows) if rows else np.full((h, w), 255, np.uint8)
    ok, png = cv2.imencode(".png", sheet)
    atomic_write_bytes(Path(path), png.tobytes())
    return Path(path)


ACTION_COLOURS = {
    "tapFromRight": "#d62728",
    "tapFromLeft": "#1f77b4",
    "draw": "#2ca02c",
    "push": "#ff7f0e",
}


def effects_figure(rows: Sequence[dict], path: Path, title: str = "",
                   paths: Mapping[str, np.ndarray] | None = None) -> Path:
    """The paper's Figure 3: one panel per manipulator, effects coloured by action.

    Each point is one ``ok`` trial's effect, drawn as seen from above with the robot at
    the bottom: right = the robot's right (+dy), up = away from the robot (-dx) [m].
    ``paths``: per trial id, the object's positions (n, 2) (x, y) [m] during the trial
    (RUN/trajectories), drawn as lines from its initial position to the point.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..core.names import MANIPULATORS

    present = set(r["manipulator"] for r in rows)
    manipulators = [m for m in MANIPULATORS if m in present] + sorted(present - set(MANIPULATORS))
    manipulators = manipulators or ["(none)"]
    cols = min(3, len(manipulators))
    nrows = (len(manipulators) + cols - 1) // cols
    fig, axes = plt.subplots(nrows, cols, figsize=(4.2 * cols, 4.2 * nrows), squeeze=False)
    lim = max([0.05] + [max(abs(r["dx"]), abs(r["dy"])) for r in rows]) * 1.1
    for ax, man in zip(axes.flat, manipulators, strict=False):
        for r in rows if paths else ():
            xy = paths.get(r["trial_id"]) if r["manipulator"] == man else None
            if xy is not None and len(xy):
                ax.plot(xy[:, 1] - r["init_y"], -(xy[:, 0] - r["init_x"]), lw=0.7, alpha=0.5,
                        c=ACTION_COLOURS.get(r["action"], "0.5"))
        for action, colour in ACTION_COLOURS.items():
            pts = [(r["dy"], -r["dx"]) for r in rows if r["manipulator"] == man and r["action"] == action]
            if pts:
                a = np.asarray(pts)
                ax.scatter(a[:, 0], a[:, 1], s=14, c=colour, label=action, alpha=0.8)
        ax.axhline(0, c="0.8", lw=0.8)
        ax.axvline(0, c="0.8", lw=0.8)
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal")
        ax.set_title(man)
        ax.set_xlabel("dy [m] (robot's right)")
        ax.set_ylabel("-dx [m] (away from the robot)")
        ax.annotate("robot", xy=(0, -lim * 0.95), ha="center", va="bottom", fontsize=8, color="0.4")
    for ax in list(axes.flat)[len(manipulators):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7, loc="upper right")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return _save_figure(fig, path, dpi=110)


# --- learning metrics ------------------------------------------------------------------

_EXPERIMENT_LABELS = {
    "hand_hand": "80% hand / 20% hand",
    "tool_tool": "80% tool / 20% tool",
    "hand_tool": "100% hand / 100% tool",
}
_SELECTION_TOOLS = ("stick", "hook", "rake")


def _pct(x: float | None) -> str:
    return "not available" if x is None else f"{100 * x:.1f}%"


def _frac(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.2f}"


def _points(x: float | None, base: float | None) -> str:
    return "" if x is None or base is None else f"{100 * (x - base):+.1f}"


def accuracy_table(metrics: dict) -> str:
    """The effect prediction accuracies beside the paper's, as a Markdown table."""
    paper = metrics["paper"]["accuracy"]
    chance = metrics["chance"]
    lines = [
        "| train / test | accuracy (per axis) | both axes | paper | action-only | gain | "
        "train rows | test rows |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, label in _EXPERIMENT_LABELS.items():
        e = metrics["experiments"].get(name)
        if e is None:
            lines.append(f"| {label} | not available | | {_pct(paper[name])} | | | | |")
        else:
            base = e.get("baseline_action_only")
            lines.append(f"| {label} | {_pct(e['accuracy'])} | {_pct(e['accuracy_both_axes'])} | "
                         f"{_pct(paper[name])} | {_pct(base)} | {_points(e['accuracy'], base)} | "
                         f"{e['train_rows']} | {e['test_rows']} |")
    lines.append(f"\nChance: {_pct(chance['per_axis'])} per axis, "
                 f"{_pct(chance['both_axes'])} for both axes at once. Action-only: for each "
                 "action, the most frequent effect bin of the training rows on each axis, "
                 "whatever the shapes; gain: what the shapes add to it [points].")
    return "\n".join(lines)


def selection_table(metrics: dict, criterion: str = "strict") -> str:
    """Tool selection scores, hand-trained (HT) and tool-trained (TT), beside the paper's
    (the paper's are for the strict criterion only)."""
    key = "selection" if criterion == "strict" else "selection_generous"
    ht, tt = metrics[key].get("hand_tool"), metrics[key].get("tool_tool")
    paper = metrics["paper"]["selection"]
    head = "| action | tool | HT | TT |"
    rule = "|---|---|---|---|"
    if criterion == "strict":
        head, rule = head + " paper HT | paper TT |", rule + "---|---|"
    lines = [head, rule]
    for action in paper["hand_tool"]:
        for tool in _SELECTION_TOOLS:
            row = [action, tool,
                   _frac(None if ht is None else ht[action].get(tool)),
                   _frac(None if tt is None else tt[action].get(tool))]
            if criterion == "strict":
                row += [_frac(paper["hand_tool"][action][tool]),
                        _frac(paper["tool_tool"][action][tool])]
            lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def measured_success_table(success: dict[str, dict[str, float]]) -> str:
    """Measured success per action (rows) and manipulator (columns), as a Markdown table:
    the fraction of ok trials whose effect reached the strict criterion's bins."""
    manipulators = list(dict.fromkeys(m for by in success.values() for m in by))
    lines = ["| action | " + " | ".join(manipulators) + " |",
             "|---|" + "---|" * len(manipulators)]
    for action, by in success.items():
        lines.append(f"| {action} | " + " | ".join(_frac(by.get(m)) for m in manipulators) + " |")
    return "\n".join(lines)


def metrics_text(metrics: dict) -> str:
    """Everything `icub-aff-sim evaluate` prints: accuracies, both selection tables and
    what was not available."""
    rows = metrics["rows"]
    s = metrics["settings"]
    parts = [
        f"Run {metrics['run']}: {rows['hand']} hand rows, {rows['tool']} tool rows "
        f"(hand effect noise {s['hand_effect_noise']:g} m, seed {s['seed']}, "
        f"train fraction {s['train_fraction']:g}).",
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
    if metrics.get("measured_success"):
        parts += ["", "Measured success: the fraction of ok trials whose effect reached the strict "
                  "criterion's bins in the action's direction (draw dx >= +2.5 cm, push "
                  "dx < -2.5 cm, tapFromRight dy < -2.5 cm, tapFromLeft dy >= +2.5 cm)", "",
                  measured_success_table(metrics["measured_success"])]
    if metrics["not_available"]:
        parts += ["", "Not available:"]
        parts += [f"- {k}: {v}" for k, v in metrics["not_available"].items()]
    return "\n".join(parts)


def write_metrics(run_dir, metrics: dict) -> Path:
    """Write RUN/report/metrics.json atomically (``run_dir``: a RunDir or its path)."""
    from ..storage.rundir import RunDir

    path = (run_dir if isinstance(run_dir, RunDir) else RunDir(run_dir)).metrics
    atomic_write_json(path, metrics)
    return path


# --- transfer between runs ------------------------------------------------------------

_PAIR_LABELS = {"hand_hand": "hand -> hand", "hand_tool": "hand -> tool",
                "tool_hand": "tool -> hand", "tool_tool": "tool -> tool"}


def markdown_table(header: Sequence[str], rows: Sequence[Sequence]) -> str:
    """A Markdown table of ``rows`` (cells formatted with str) under ``header``."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def transfer_table(result: dict, train_label: str = "A", test_label: str = "B") -> str:
    """Accuracies of a transfer (train_label's networks on test_label's rows) beside the
    action-only baselines and test_label's own networks, as a Markdown table."""
    rows = []
    for pair, label in _PAIR_LABELS.items():
        p, r = result["pairs"].get(pair) or {}, result["references"].get(pair) or {}
        if not p and not r:
            continue
        acc, base = p.get("accuracy"), p.get("baseline_action_only")
        rows.append((label, _pct(acc), "" if base is None else _pct(base), _points(acc, base),
                     _pct(r.get("accuracy")), _pct(r.get("baseline_action_only")),
                     p.get("test_rows", r.get("test_rows"))))
    return markdown_table(("train -> test", f"{train_label} network", f"{train_label} action-only",
                           "gain", f"{test_label} network", f"{test_label} action-only",
                           "test rows"), rows)


def transfer_selection_table(result: dict, train_label: str = "A", test_label: str = "B") -> str:
    """Every action's tool selection (strict criterion) by train_label's hand-trained
    network and by test_label's, on test_label's tool views, beside test_label's measured
    success of each tool."""
    ours = (result.get("selection") or {}).get("hand_tool")
    theirs = (result.get("reference_selection") or {}).get("hand_tool")
    counts = result.get("measured_success_counts", {})
    rows = []
    for action in dict.fromkeys([*(ours or {}), *(theirs or {}), *counts]):
        tools = dict.fromkeys([*((ours or {}).get(action) or {}), *(counts.get(action) or {})])
        for tool in tools:
            c = (counts.get(action) or {}).get(tool)
            rows.append((action, tool, _frac(None if ours is None else ours[action].get(tool)),
                         _frac(None if theirs is None else theirs[action].get(tool)),
                         "no trials" if c is None else f"{c[0] / c[1]:.2f} ({c[0]}/{c[1]})"))
    return markdown_table(("action", "tool", f"{train_label} hand-trained",
                           f"{test_label} hand-trained", f"{test_label} measured success"), rows)


def transfer_limits_tables(result: dict, train_label: str = "A", test_label: str = "B") -> str:
    """What limits a transfer, as two Markdown tables: how much each of test_label's
    manipulators falls in the component cells of each of train_label's hand postures (to
    train_label's hand-trained network), and the overlap of the two runs' effect bins
    per manipulator and action (x / y)."""
    parts = []
    looks = result.get("looks_like") or {}
    if looks:
        postures = list(next(iter(looks.values())))
        parts += [f"| {test_label} manipulator | " + " | ".join(
                      f"like {train_label} {p}" for p in postures) + " |",
                  "|---|" + "---|" * len(postures)]
        parts += [f"| {m} | " + " | ".join(f"{by[p]:.2f}" for p in postures) + " |"
                  for m, by in looks.items()]
    cells = result.get("effect_cells") or {}
    if cells:
        actions = list(dict.fromkeys(a for by in cells.values() for a in by))
        parts += ["", "| manipulator | " + " | ".join(f"{a} (x / y)" for a in actions) + " |",
                  "|---|" + "---|" * len(actions)]
        for m, by in cells.items():
            parts.append(f"| {m} | " + " | ".join(
                "" if a not in by else f"{by[a]['overlap_x']:.2f} / {by[a]['overlap_y']:.2f}"
                for a in actions) + " |")
    return "\n".join(parts).strip("\n")


def transfer_text(result: dict) -> str:
    """Everything `icub-aff-sim transfer` prints."""
    rows, s = result["rows"], result["settings"]
    parts = [
        f"Trained on {result['train']} ({rows['train']['hand']} hand, {rows['train']['tool']} "
        f"tool rows), tested on {result['test']} ({rows['test']['hand']} hand, "
        f"{rows['test']['tool']} tool rows); hand effect noise {s['hand_effect_noise']:g} m, "
        f"seed {s['seed']}.",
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
    if result["not_available"]:
        parts += ["", "Not available:"]
        parts += [f"- {k}: {v}" for k, v in result["not_available"].items()]
    return "\n".join(parts)


def transfer_figure(result: dict, path: Path, pair: str = "hand_tool",
                    train_label: str = "sim-trained network",
                    test_label: str = "real robot") -> Path:
    """Per action (columns) and axis (rows): the share of the test rows that the train
    run's network predicts in each effect bin, beside the share observed there."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..learning.metrics import bin_labels

    bins = ((result["pairs"].get(pair) or {}).get("bins")) or {}
    actions = list(bins) or ["(none)"]
    edges = tuple(result["settings"]["network"]["effect_edges"])
    labels = [t.replace(", ", ",\n") for t in bin_labels(edges)]
    fig, axes = plt.subplots(2, len(actions), figsize=(3.3 * len(actions), 6.2), squeeze=False,
                             sharey=True)
    x = np.arange(len(labels))
    for j, action in enumerate(actions):
        for i, axis in enumerate(("x", "y")):
            ax = axes[i, j]
            b = bins.get(action)
            if b is not None:
                ax.bar(x - 0.2, b[f"predicted_{axis}"], 0.4, color="#1f77b4", label=train_label)
                ax.bar(x + 0.2, b[f"observed_{axis}"], 0.4, color="#ff7f0e", label=test_label)
            ax.set_xticks(x, labels, fontsize=6)
            ax.set_ylim(0, 1)
            ax.set_title(f"{action}: d{axis} [m]" + (f" ({b['rows']} rows)" if b else ""),
                         fontsize=9)
    axes[0, 0].set_ylabel("share of rows")
    axes[1, 0].set_ylabel("share of rows")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"{_PAIR_LABELS.get(pair, pair)}: effect bins predicted (argmax per axis) "
                 "and observed", fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    atomic_write_bytes(Path(path), buf.getvalue())
    return Path(path)


def transfer_section(result: dict, figure: str | None = None) -> list[str]:
    """The report.md section "From simulation to the real robot": the transfer of this
    (simulated) run's networks to the real robot's run, with the baselines and a figure."""
    pairs, refs = result["pairs"], result["references"]
    lines = ["## From simulation to the real robot", "",
             f"The networks trained on this run's simulated trials and views, asked about the "
             f"real iCub's trials (`{result['test']}`, with the real views); beside them the "
             "action-only baseline trained on the same simulated rows, and the networks "
             "trained on the real robot's own rows (all rows, tested on the same rows).", "",
             transfer_table(result, "sim", "real"), ""]
    ht, ref = pairs.get("hand_tool"), refs.get("hand_tool")
    if ht is not None:
        verdict = "above" if ht["accuracy"] > ht["baseline_action_only"] else "not above"
        ref_text = "" if ref is None else (f"; the real-hand-trained network reaches "
                                           f"{_pct(ref['accuracy'])}")
        lines += [f"Sim hands -> real tools: {_pct(ht['accuracy'])}, {verdict} the action-only "
                  f"guess from the same simulated rows ({_pct(ht['baseline_action_only'])})"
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
    if result["not_available"]:
        lines += ["Not available: " + "; ".join(f"{k}: {v}" for k, v in
                                                 result["not_available"].items()) + ".", ""]
    return lines


# --- the tool benchmark: tools the robot never saw ---------------------------------------


def _save_figure(fig, path: Path, dpi: int = 100) -> Path:
    """Write a matplotlib figure as a PNG atomically (its folder made) and close it."""
    import io

    import matplotlib.pyplot as plt

    path = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return path


def misjudged_tools(entry: dict) -> dict[str, str]:
    """{tool: "scored high, failed" | "scored low, succeeded"} for one action of a
    tool benchmark: with k tools succeeding (measured success >= 0.5), the tools among the
    k best scored that failed, and the succeeding tools scored below them (the
    threshold-free cut the AUC summarises)."""
    tools = {n: t for n, t in entry["tools"].items() if t["success"] is not None}
    k = sum(t["success"] >= 0.5 for t in tools.values())
    ranked = sorted(tools, key=lambda n: (-tools[n]["score"], n))
    top = set(ranked[:k])
    out = {}
    for n in ranked:
        good = tools[n]["success"] >= 0.5
        if n in top and not good:
            out[n] = "scored high, failed"
        elif n not in top and good:
            out[n] = "scored low, succeeded"
    return out


def _views(views_dir):
    from ..storage.rundir import ViewsDir

    return views_dir if isinstance(views_dir, ViewsDir) else ViewsDir(Path(views_dir))


def family_sheet(bench: dict, views_dir: Path, path: Path, action: str = "draw",
                 view: int = 0, columns: int = 6) -> Path:
    """A contact sheet of the family: one silhouette per tool (its view ``view``), each
    tile marked with its measured success at ``action`` and the hand-trained network's
    score; green frame: succeeded (>= 0.5), grey: failed; a red title marks the tools
    the network misjudges (misjudged_tools)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    entry = bench[action]
    names = list(entry["tools"])
    wrong = misjudged_tools(entry)
    rows = (len(names) + columns - 1) // columns
    fig, axes = plt.subplots(rows, columns, figsize=(2.1 * columns, 2.4 * rows), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for ax, name in zip(axes.flat, names, strict=False):
        t = entry["tools"][name]
        png = _views(views_dir).png(name, view)
        img = cv2.imread(str(png), cv2.IMREAD_GRAYSCALE) if png.exists() else None
        if img is not None and img.any():
            ys, xs = np.nonzero(img)  # crop to the silhouette, a square with a margin
            cy, cx = (ys.min() + ys.max()) / 2, (xs.min() + xs.max()) / 2
            half = 0.6 * max(ys.max() - ys.min(), xs.max() - xs.min(), 8)
            y0, y1 = int(max(0, cy - half)), int(min(img.shape[0], cy + half + 1))
            x0, x1 = int(max(0, cx - half)), int(min(img.shape[1], cx + half + 1))
            ax.imshow(255 - img[y0:y1, x0:x1], cmap="gray", vmin=0, vmax=255)
        ok = t["success"] is not None and t["success"] >= 0.5
        ax.axis("on")
        ax.set_xticks([])
        ax.set_yticks([])
        for spine in ax.spines.values():
            spine.set_color("#2ca02c" if ok else "0.6")
            spine.set_linewidth(3 if ok else 1)
        success = "n/a" if t["success"] is None else f"{t['success']:.2f}"
        head = t["parameters"].get("head", "")
        ax.set_title(f"{name} ({head})\n{action} {success} | score {t['score']:.2f}", fontsize=8,
                     color="#d62728" if name in wrong else "black")
    fig.suptitle(f"The tool family: measured {action} success | hand-trained score "
                 f"(green frame: success >= 0.5; red title: misjudged)", fontsize=10)
    fig.tight_layout()
    return _save_figure(fig, path)


def benchmark_scatter(bench: dict, path: Path) -> Path:
    """Per action: each family tool's selection score (hand-trained: filled; trained on
    the classic tools: hollow) against its measured success."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    actions = list(bench)
    fig, axes = plt.subplots(1, len(actions), figsize=(4.2 * len(actions), 4.2), squeeze=False)
    for ax, a in zip(axes.flat, actions, strict=True):
        e = bench[a]
        tools = [t for t in e["tools"].values() if t["success"] is not None]
        x = np.array([t["success"] for t in tools])
        ax.scatter(x, [t["score"] for t in tools], s=22, c=ACTION_COLOURS.get(a, "k"),
                   label="trained on hands")
        ax.scatter(x, [t["score_tool_trained"] for t in tools], s=22, facecolors="none",
                   edgecolors="0.4", label="trained on stick, rake, hook")
        ax.axvline(0.5, c="0.8", lw=0.8, ls="--")
        auc = e["auc"]
        base = e["baseline_tool_trained"]["auc"]
        ax.set_title(f"{a}: AUC {'n/a' if auc is None else f'{auc:.2f}'} "
                     f"(tool-trained {'n/a' if base is None else f'{base:.2f}'})", fontsize=9)
        ax.set_xlim(-0.05, 1.05)
        ax.set_ylim(-0.05, 1.05)
        ax.set_xlabel("measured success")
        ax.set_ylabel("selection score (strict)")
    axes.flat[0].legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    return _save_figure(fig, path)


def _num(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.2f}"


def tool_benchmark_table(bench: dict) -> str:
    """Per action: AUC, Spearman and top-5 precision of the hand-trained network beside
    the network trained on the classic tools."""
    lines = ["| action | tools succeeding | AUC (hands) | AUC (classic tools) | Spearman (hands) | "
             "Spearman (classic tools) | top-5 precision (hands) | top-5 precision (classic tools) |",
             "|---|---|---|---|---|---|---|---|"]
    for a, e in bench.items():
        b = e["baseline_tool_trained"]
        lines.append(f"| {a} | {e['tools_succeeding']} of {e['tools_scored']} | {_num(e['auc'])} | "
                     f"{_num(b['auc'])} | {_num(e['spearman'])} | {_num(b['spearman'])} | "
                     f"{_num(e['top5_precision'])} | {_num(b['top5_precision'])} |")
    return "\n".join(lines)


def tool_ranking_table(bench: dict, action: str = "draw") -> str:
    """Every family tool for one action, best hand-trained score first, with its
    parameters, measured success and whether the network misjudges it."""
    e = bench[action]
    wrong = misjudged_tools(e)
    lines = ["| rank | tool | head | shaft [cm] | head [cm] | angle [deg] | drop [cm] | "
             "radius [mm] | success | score (hands) | score (classic tools) | misjudged |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    ranked = sorted(e["tools"], key=lambda n: (-e["tools"][n]["score"], n))
    for i, n in enumerate(ranked, start=1):
        t = e["tools"][n]
        p = t["parameters"]
        head = p["head"]
        angle = f"{p['head_angle']:.0f}" if head == "angled" else ""
        drop = f"{p['blade_drop'] * 100:.1f}" if head == "rake" else ""
        length = f"{p['head_length'] * 100:.1f}" if head != "none" else ""
        lines.append(f"| {i} | {n} | {head} | {p['shaft_length'] * 100:.1f} | {length} | {angle} | "
                     f"{drop} | {p['radius'] * 1000:.1f} | {_num(t['success'])} | "
                     f"{t['score']:.2f} | {t['score_tool_trained']:.2f} | {wrong.get(n, '')} |")
    return "\n".join(lines)


def tool_benchmark_section(bench: dict, rejected: list[dict] | None = None,
                           sheet: str | None = None, scatter: str | None = None) -> list[str]:
    """The report section "Tools the robot never saw" (Markdown lines)."""
    n = len(next(iter(bench.values()))["tools"]) if bench else 0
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
    if "draw" in bench:
        wrong = misjudged_tools(bench["draw"])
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
