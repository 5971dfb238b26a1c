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
