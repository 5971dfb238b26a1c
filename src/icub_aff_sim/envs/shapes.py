"""The shape descriptors an environment observes: the 12 network descriptors of a view of
each manipulator and object, from a views table or rendered on first use.

With ``views`` (a views folder, or a run holding one) a trial sees one of that shape's
views, picked by its seed, as the network's rows do (learning/expansion.py: one row per
view). Without it, each shape is rendered once, on first use, from the view plan's first
view (pipeline/imagine.py; about 1 s a shape), and every trial sees that view.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from gymnasium import spaces

from ..core.errors import DatasetError
from ..core.names import NETWORK_DESCRIPTORS, OBJECTS
from ..learning.expansion import shape_views
from ..models.catalog import ToolCatalog
from ..storage.rundir import ViewsDir
from ..storage.schema import read_views

#: The 12 descriptors, in the network's order (core/names.NETWORK_DESCRIPTORS).
N_DESCRIPTORS = len(NETWORK_DESCRIPTORS)
#: The first five descriptors are ratios within [0, 1] (vision/features.describe); the
#: normalised central moments nu_pq grow with a silhouette's elongation as (length /
#: width) ** ((p + q) / 2): a 1 px wide line across the eye's 320x240 (400 px) gives
#: nu20 ~ 33 and third moments below 400 ** 1.5 = 8,000, so 10,000 bounds them all.
MOMENT_LIMIT = 1e4


def descriptor_box() -> spaces.Box:
    """The observation space of one shape's 12 descriptors."""
    ratios = sum(d in RATIO_DESCRIPTORS for d in NETWORK_DESCRIPTORS)
    low = np.array([0.0] * ratios + [-MOMENT_LIMIT] * (N_DESCRIPTORS - ratios))
    high = np.array([1.0] * ratios + [MOMENT_LIMIT] * (N_DESCRIPTORS - ratios))
    return spaces.Box(low, high, (N_DESCRIPTORS,), np.float64)


RATIO_DESCRIPTORS = ("convexity", "eccentricity", "compactness", "circularity", "squareness")


#: Views rendered when a shape's first view cannot be described.
FALLBACK_VIEWS = 4


class ShapeDescriptors:
    """The descriptor vectors of shapes: ``of(shape, seed, kind)`` -> (12,) float64."""

    def __init__(self, views: Path | str | None = None, catalog: ToolCatalog | None = None):
        self.catalog = catalog or ToolCatalog.builtin()
        self.table = None
        if views is not None:
            folder = ViewsDir.of(Path(views))
            if not folder.table.exists():
                raise DatasetError(f"{views} holds no views table ({folder.table}): render "
                                   f"the shapes with `icub-aff-sim imagine ... --out {views}`")
            self.table = read_views(folder.table)
        self._cache: dict[tuple[str, str | None], np.ndarray] = {}

    def views_of(self, shape: str, kind: str | None = None,
                 catalog: ToolCatalog | None = None) -> np.ndarray:
        """(n, 12) views of ``shape``; an object's usable with a manipulator of ``kind``;
        ``catalog``: where a generated tool's model is (default: the one given at start)."""
        key = (shape, kind if shape in OBJECTS else None)
        if key not in self._cache:
            if self.table is not None:
                values = shape_views(self.table, shape, key[1])[1]
                if len(values) == 0:
                    raise DatasetError(f"the views table has no views of {shape}")
            else:
                values = self._imagined(shape, catalog or self.catalog)
            self._cache[key] = np.ascontiguousarray(values, dtype=np.float64)
        return self._cache[key]

    def of(self, shape: str, seed: int, kind: str | None = None,
           catalog: ToolCatalog | None = None) -> np.ndarray:
        """The descriptors of the view of ``shape`` a trial of ``seed`` sees."""
        values = self.views_of(shape, kind, catalog)
        return values[int(seed) % len(values)].copy()

    @staticmethod
    def _imagined(shape: str, catalog: ToolCatalog) -> np.ndarray:
        from ..pipeline.imagine import imagine

        result = imagine([shape], 1, progress=False, catalog=catalog)
        rows = result.rows
        if not rows:  # a plan's first view can leave the image (a long tool held out over
            # the table): the first of a few views that is described
            result = imagine([shape], FALLBACK_VIEWS, progress=False, catalog=catalog)
            rows = result.rows
        if not rows:
            raise DatasetError(f"the view of {shape} could not be described: "
                               f"{result.failures[0][2] if result.failures else 'no view'}")
        return np.array([[row[d] for d in NETWORK_DESCRIPTORS] for row in rows[:1]])
