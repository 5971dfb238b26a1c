"""Figures for a person to look at: silhouettes, effects, a transfer's bins, a tool family.

Knows nothing of how the data was made; takes masks, trial rows and results, and writes
PNG atomically.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import cv2
import numpy as np

from ..core.io import atomic_write_bytes
from ..learning.metrics import bin_labels
from ..learning.tool_benchmark import ToolBenchmark
from ..learning.transfer import Transfer
from .tables import PAIR_LABELS, misjudged_tools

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
    return save_figure(fig, path, dpi=110)


def save_figure(fig, path: Path, dpi: int = 100) -> Path:
    """Write a matplotlib figure as a PNG atomically (its folder made) and close it."""
    import io

    import matplotlib.pyplot as plt

    path = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return path


def transfer_figure(result: Transfer, path: Path, pair: str = "hand_tool",
                    train_label: str = "sim-trained network",
                    test_label: str = "real robot") -> Path:
    """Per action (columns) and axis (rows): the share of the test rows that the train
    run's network predicts in each effect bin, beside the share observed there."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scores = result.pairs.get(pair)
    bins = (scores.bins if scores is not None else None) or {}
    actions = list(bins) or ["(none)"]
    edges = tuple(result.settings.network["effect_edges"])
    labels = [t.replace(", ", ",\n") for t in bin_labels(edges)]
    fig, axes = plt.subplots(2, len(actions), figsize=(3.3 * len(actions), 6.2), squeeze=False,
                             sharey=True)
    x = np.arange(len(labels))
    for j, action in enumerate(actions):
        for i, axis in enumerate(("x", "y")):
            ax = axes[i, j]
            b = bins.get(action)
            if b is not None:
                ax.bar(x - 0.2, getattr(b, f"predicted_{axis}"), 0.4, color="#1f77b4",
                       label=train_label)
                ax.bar(x + 0.2, getattr(b, f"observed_{axis}"), 0.4, color="#ff7f0e",
                       label=test_label)
            ax.set_xticks(x, labels, fontsize=6)
            ax.set_ylim(0, 1)
            ax.set_title(f"{action}: d{axis} [m]" + (f" ({b.rows} rows)" if b else ""),
                         fontsize=9)
    axes[0, 0].set_ylabel("share of rows")
    axes[1, 0].set_ylabel("share of rows")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"{PAIR_LABELS.get(pair, pair)}: effect bins predicted (argmax per axis) "
                 "and observed", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path, dpi=110)


def _views(views_dir):
    from ..storage.rundir import ViewsDir

    return views_dir if isinstance(views_dir, ViewsDir) else ViewsDir(Path(views_dir))


def family_sheet(bench: ToolBenchmark, views_dir: Path, path: Path, action: str = "draw",
                 view: int = 0, columns: int = 6) -> Path:
    """A contact sheet of the family: one silhouette per tool (its view ``view``), each
    tile marked with its measured success at ``action`` and the hand-trained network's
    score; green frame: succeeded (>= 0.5), grey: failed; a red title marks the tools
    the network misjudges (misjudged_tools)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    entry = bench.actions[action]
    names = list(entry.tools)
    wrong = misjudged_tools(entry)
    rows = (len(names) + columns - 1) // columns
    fig, axes = plt.subplots(rows, columns, figsize=(2.1 * columns, 2.4 * rows), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for ax, name in zip(axes.flat, names, strict=False):
        t = entry.tools[name]
        png = _views(views_dir).png(name, view)
        img = cv2.imread(str(png), cv2.IMREAD_GRAYSCALE) if png.exists() else None
        if img is not None and img.any():
            ys, xs = np.nonzero(img)  # crop to the silhouette, a square with a margin
            cy, cx = (ys.min() + ys.max()) / 2, (xs.min() + xs.max()) / 2
            half = 0.6 * max(ys.max() - ys.min(), xs.max() - xs.min(), 8)
            y0, y1 = int(max(0, cy - half)), int(min(img.shape[0], cy + half + 1))
            x0, x1 = int(max(0, cx - half)), int(min(img.shape[1], cx + half + 1))
            ax.imshow(255 - img[y0:y1, x0:x1], cmap="gray", vmin=0, vmax=255)
        ok = t.success is not None and t.success >= 0.5
        ax.axis("on")
        ax.set_xticks([])
        ax.set_yticks([])
        for spine in ax.spines.values():
            spine.set_color("#2ca02c" if ok else "0.6")
            spine.set_linewidth(3 if ok else 1)
        success = "n/a" if t.success is None else f"{t.success:.2f}"
        head = t.parameters.get("head", "")
        ax.set_title(f"{name} ({head})\n{action} {success} | score {t.score:.2f}", fontsize=8,
                     color="#d62728" if name in wrong else "black")
    fig.suptitle(f"The tool family: measured {action} success | hand-trained score "
                 f"(green frame: success >= 0.5; red title: misjudged)", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)


def benchmark_scatter(bench: ToolBenchmark, path: Path) -> Path:
    """Per action: each family tool's selection score (hand-trained: filled; trained on
    the classic tools: hollow) against its measured success."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    actions = list(bench.actions)
    fig, axes = plt.subplots(1, len(actions), figsize=(4.2 * len(actions), 4.2), squeeze=False)
    for ax, a in zip(axes.flat, actions, strict=True):
        e = bench.actions[a]
        tools = [t for t in e.tools.values() if t.success is not None]
        x = np.array([t.success for t in tools])
        ax.scatter(x, [t.score for t in tools], s=22, c=ACTION_COLOURS.get(a, "k"),
                   label="trained on hands")
        ax.scatter(x, [t.score_tool_trained for t in tools], s=22, facecolors="none",
                   edgecolors="0.4", label="trained on stick, rake, hook")
        ax.axvline(0.5, c="0.8", lw=0.8, ls="--")
        auc = e.summary.auc
        base = e.baseline_tool_trained.auc
        ax.set_title(f"{a}: AUC {'n/a' if auc is None else f'{auc:.2f}'} "
                     f"(tool-trained {'n/a' if base is None else f'{base:.2f}'})", fontsize=9)
        ax.set_xlim(-0.05, 1.05)
        ax.set_ylim(-0.05, 1.05)
        ax.set_xlabel("measured success")
        ax.set_ylabel("selection score (strict)")
    axes.flat[0].legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    return save_figure(fig, path)
