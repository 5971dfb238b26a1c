"""Figures for a person to look at: the contact sheet of silhouettes.

Knows nothing of how the data was made; takes masks and writes PNG.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import cv2
import numpy as np

from .dataset import atomic_write_bytes, atomic_write_json

THUMB = (128, 96)  # (width, height) [px]
LABEL_W = 110  # [px]


def contact_sheet(
    masks: Mapping[str, Sequence[np.ndarray | None]], path: Path, thumb: tuple[int, int] = THUMB
) -> Path:
    """One row of thumbnails per shape (label on the left); failed views drawn crossed out."""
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
                tile = 255 - cv2.resize(mask.astype(np.uint8) * 255, (w, h), interpolation=cv2.INTER_AREA)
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


def effects_figure(rows: Sequence[dict], path: Path, title: str = "") -> Path:
    """The paper's Figure 3: one panel per manipulator, effects coloured by action.

    Each point is one ``ok`` trial's effect, drawn as seen from above with the robot at
    the bottom: right = the robot's right (+dy), up = away from the robot (-dx) [m].
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .vocabulary import MANIPULATORS

    present = set(r["manipulator"] for r in rows)
    manipulators = [m for m in MANIPULATORS if m in present] + sorted(present - set(MANIPULATORS))
    manipulators = manipulators or ["(none)"]
    cols = min(3, len(manipulators))
    nrows = (len(manipulators) + cols - 1) // cols
    fig, axes = plt.subplots(nrows, cols, figsize=(4.2 * cols, 4.2 * nrows), squeeze=False)
    lim = max([0.05] + [max(abs(r["dx"]), abs(r["dy"])) for r in rows]) * 1.1
    for ax, man in zip(axes.flat, manipulators, strict=False):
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
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return path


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


def accuracy_table(metrics: dict) -> str:
    """The effect prediction accuracies beside the paper's, as a Markdown table."""
    paper = metrics["paper"]["accuracy"]
    chance = metrics["chance"]
    lines = [
        "| train / test | accuracy (per axis) | both axes | paper | train rows | test rows |",
        "|---|---|---|---|---|---|",
    ]
    for name, label in _EXPERIMENT_LABELS.items():
        e = metrics["experiments"].get(name)
        if e is None:
            lines.append(f"| {label} | not available | | {_pct(paper[name])} | | |")
        else:
            lines.append(f"| {label} | {_pct(e['accuracy'])} | {_pct(e['accuracy_both_axes'])} | "
                         f"{_pct(paper[name])} | {e['train_rows']} | {e['test_rows']} |")
    lines.append(f"\nChance: {_pct(chance['per_axis'])} per axis, "
                 f"{_pct(chance['both_axes'])} for both axes at once.")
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
    if metrics["not_available"]:
        parts += ["", "Not available:"]
        parts += [f"- {k}: {v}" for k, v in metrics["not_available"].items()]
    return "\n".join(parts)


def write_metrics(run_dir, metrics: dict) -> Path:
    """Write RUN/report/metrics.json atomically (``run_dir``: a RunDir or its path)."""
    from .rundir import RunDir

    path = (run_dir if isinstance(run_dir, RunDir) else RunDir(run_dir)).metrics
    atomic_write_json(path, metrics)
    return path
