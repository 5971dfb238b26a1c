"""Figures for a person to look at: the contact sheet of silhouettes.

Knows nothing of how the data was made; takes masks and writes PNG.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import cv2
import numpy as np

from .dataset import atomic_write_bytes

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

    manipulators = list(dict.fromkeys(r["manipulator"] for r in rows)) or ["(none)"]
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
