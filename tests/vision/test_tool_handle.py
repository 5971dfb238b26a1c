"""The 2016 tools' handle: in the model, seen and never touched; in the silhouette, only
when TOOL_HANDLE_IN_MASK asks for it (assets/tools/README.md, docs/calibration/tools.md)."""

import numpy as np
import pytest

from icub_aff_sim.models.props import GRIP_FRONT, GRIP_RADIUS, TOOL_SPECS
from icub_aff_sim.sim.scene import build_scene
from icub_aff_sim.vision import silhouette
from icub_aff_sim.vision.silhouette import Imaginer
from icub_aff_sim.vision.view_plan import view_plan


@pytest.mark.parametrize("tool", ["stick", "rake", "hook"])
def test_the_handle_is_seen_never_touched(tool):
    scene = build_scene(tool, "pear")
    m = scene.model
    handle = next(m.geom(g) for g in range(m.ngeom) if m.geom(g).name.endswith(f"{tool}/handle"))
    assert handle.contype == 0 and handle.conaffinity == 0 and handle.group == 3
    assert handle.id not in scene.tool_geoms  # no scene's silhouette or contact check reads it
    body = m.body(int(handle.bodyid[0]))
    assert body.mass[0] == pytest.approx(TOOL_SPECS[tool].mass)  # the tool's own inertia
    # 4.8 cm across, 15 cm from end to end along the shaft
    assert handle.size[0] == pytest.approx(GRIP_RADIUS)
    assert 2 * handle.size[1] + 2 * GRIP_RADIUS == pytest.approx(TOOL_SPECS[tool].handle_back + GRIP_FRONT)


def _stick_masks(monkeypatch, choice: str) -> list[np.ndarray]:
    monkeypatch.setattr(silhouette, "TOOL_HANDLE_IN_MASK", choice)
    imaginer = Imaginer("stick")
    try:
        return [imaginer.render(v) for v in view_plan("stick", "published", 2017)[:3]]
    finally:
        imaginer.close()


def test_the_handle_widens_the_silhouette_only_when_asked(monkeypatch):
    none, occluded, whole = (_stick_masks(monkeypatch, c) for c in ("none", "occluded", "whole"))
    for a, b, c in zip(none, occluded, whole, strict=True):
        assert (b | a).sum() == b.sum()  # the shaft's pixels stay; the handle adds to them
        assert b.sum() > 1.1 * a.sum()  # the handle, where the fist leaves it to be seen
        assert c.sum() >= b.sum() and (c & ~b).any()  # and the fingers over it
    assert silhouette.TOOL_HANDLE_CHOICES == ("none", "occluded", "whole")
