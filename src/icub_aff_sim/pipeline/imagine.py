"""The imagination run: every view of every shape rendered and described, then written to a views folder.

Compute returns, edges write: :func:`imagine` renders the views of
:func:`~icub_aff_sim.vision.view_plan.view_plan` with
:class:`~icub_aff_sim.vision.silhouette.Imaginer` and returns them (masks and
descriptors); :func:`write_imagination` writes the PNG masks, the views tables and the
contact sheet; :func:`fingerprint` names what decides the views, so a run's views are
rendered again when it changes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from ..models import eye
from ..models.catalog import ToolCatalog
from ..vision.silhouette import Imaginer, RenderedView
from ..vision.view_plan import PUBLISHED, TOOL_TOWARD_EYE_POSES_FILE, check_views, view_plan


@dataclass
class Imagination:
    """What :func:`imagine` computed: every rendered view, in shape then view order."""

    views: list[RenderedView] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def rows(self) -> list[dict]:
        """One row per described view: shape, view and the 13 descriptors."""
        return [{"shape": v.shape, "view": v.view, **v.descriptors} for v in self.views if v.error is None]

    @property
    def failures(self) -> list[tuple[str, int, str]]:
        """(shape, view, reason) of every view that could not be described."""
        return [(v.shape, v.view, v.error) for v in self.views if v.error is not None]

    @property
    def counts(self) -> dict[str, int]:
        """Views rendered per shape."""
        out: dict[str, int] = {}
        for v in self.views:
            out[v.shape] = out.get(v.shape, 0) + 1
        return out


def imagine(
    shapes: list[str],
    n_views: int | str = PUBLISHED,
    size: tuple[int, int] = eye.EYE_IMAGE_SIZE,
    seed: int = 0,
    progress: bool = True,
    catalog: ToolCatalog | None = None,
) -> Imagination:
    """Render and describe the views of every shape (``n_views``: a count or "published";
    ``catalog``: the run's manipulators, default the built-in ones).

    Names and the view count are checked before anything renders. Writes nothing: see
    :func:`write_imagination`.
    """
    import time

    from ..core.progress import Progress

    catalog = catalog or ToolCatalog.builtin()
    for shape in shapes:
        catalog.check_shape(shape)
    check_views(n_views)
    start = time.perf_counter()
    plans = {shape: view_plan(shape, n_views, seed, catalog) for shape in dict.fromkeys(shapes)}
    result = Imagination()
    bar = Progress(sum(map(len, plans.values())), "imagine", "view", enabled=progress)
    for shape, plan in plans.items():
        imaginer = Imaginer(shape, *size, catalog=catalog)
        try:
            for rv in imaginer.views(plan):
                result.views.append(rv)
                bar.update(1, {"failed": len(result.failures)})
        finally:
            imaginer.close()
    bar.close()
    result.seconds = time.perf_counter() - start
    return result


#: The package's modules whose code decides what a view looks like (the scene, the
#: robot's pose and eye, the props, the masks and their descriptors, how they are written).
_VIEW_MODULES = ("vision", "sim", "models", "core/names", "pipeline/imagine")


def fingerprint() -> str:
    """What decides the views beyond a config (:func:`assets.fingerprint` of
    :data:`_VIEW_MODULES` and the process's numerics): a run's views are rendered again when it changes, so a
    simulator change is never hidden behind views made before it."""
    from ..models.assets import fingerprint as digest

    return digest(_VIEW_MODULES, ("mujoco", "icub-models"), data=(TOOL_TOWARD_EYE_POSES_FILE,),
                  numerics=True)


def write_imagination(result: Imagination, out_dir) -> None:
    """Write ``<shape>/NNN.png`` (binary masks, 0/255), ``views.parquet`` and ``views.csv``
    (one row per good view), ``view_errors.csv`` when a view failed, ``contact_sheet.png``
    (each tile cut to its silhouette: hands span about 90 px of the eye's 320x240).
    """
    from pathlib import Path

    from ..analysis.figures import contact_sheet
    from ..core.io import atomic_write_bytes, make_dirs, writing
    from ..storage.rundir import ViewsDir
    from ..storage.schema import views_table
    from ..storage.tables import write_views

    out = out_dir if isinstance(out_dir, ViewsDir) else ViewsDir(Path(out_dir))
    sheet: dict[str, list] = {}
    for rv in result.views:
        png_path = out.png(rv.shape, rv.view)
        make_dirs(png_path.parent)
        _, png = cv2.imencode(".png", rv.mask.astype(np.uint8) * 255)
        atomic_write_bytes(png_path, png.tobytes())
        sheet.setdefault(rv.shape, []).append(None if rv.error else rv.mask)
    write_views(views_table(result.rows), out)
    errors_csv = out.errors
    if result.failures:
        text = "shape,view,reason\n" + "".join(f"{s},{v},{r}\n" for s, v, r in result.failures)
        atomic_write_bytes(errors_csv, text.encode())
    else:
        with writing(errors_csv):  # a stale list of failures must not stay
            errors_csv.unlink(missing_ok=True)
    contact_sheet(sheet, out.contact_sheet, crop=True)


__all__ = ["Imagination", "imagine", "fingerprint", "write_imagination"]
