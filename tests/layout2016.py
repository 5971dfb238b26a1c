"""Folders in the 2016 tool dataset's layout (``<tool>/<object>/<action>/effData.txt``),
made from an effects file in the 2017 tool file's row format: the real one's pear and
ylego rows, or tests/synthetic.py's."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from icub_aff_sim.core.names import ACTION_NAMES, MANIPULATORS, OBJECTS, Action

ROOT = Path(__file__).resolve().parents[1]
_NAMES = {str(m.published_id): m.name for m in MANIPULATORS.values()}
_NAMES.update({str(o.published_id): o.name for o in OBJECTS.values() if o.published_id})


def real_dataset() -> Path | None:
    """The published hand-posture dataset beside the checkout (or in
    ICUB_AFF_SIM_REAL_DATA), None when absent."""
    env = os.environ.get("ICUB_AFF_SIM_REAL_DATA")
    path = Path(env) if env else ROOT.parent / "shared" / "datasets" / "hand-posture-affordances"
    return path if (path / "tool_exp.txt").is_file() else None


def tools2016_descriptors() -> Path | None:
    """The 2016 dataset's descriptor table beside the checkout, None when absent."""
    path = ROOT.parent / "shared" / "datasets" / "tools-2016"
    return path if (path / "descData.txt").is_file() else None


def write_2016_layout(eff_file: Path, dst: Path, short: bool = False,
                      desc_file: Path | None = None) -> dict[tuple[str, str, str], list[str]]:
    """Rows of ``eff_file`` (``tool object action x0 y0 u0 v0 x1 y1 u1 v1``, names or
    published ids) arranged as dst/<tool>/<object>/<action>/effData.txt, each row as
    given (``short``: the 8 numbers alone); ``desc_file`` copied beside the folders.
    Returns {cell: rows}."""
    cells: dict[tuple[str, str, str], list[str]] = {}
    for line in Path(eff_file).read_text().splitlines():
        t = line.split()
        if not t:
            continue
        tool, obj = _NAMES.get(t[0], t[0]), _NAMES.get(t[1], t[1])
        if MANIPULATORS[tool].kind != "tool":
            continue
        action = Action.parse(t[2]).label
        cells.setdefault((tool, obj, action), []).append(" ".join(t[3:] if short else t))
    for (tool, obj, action), rows in cells.items():
        assert action in ACTION_NAMES
        folder = dst / tool / obj / action
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "effData.txt").write_text("\n".join(rows) + "\n")
    if desc_file is not None:
        shutil.copyfile(desc_file, dst / Path(desc_file).name)
    return cells


def known_descriptor_lines(src: Path, dst: Path) -> int:
    """descData.txt (+ header) of ``src`` copied to ``dst`` with the views of shapes this
    simulator models (core.names): returns how many views were kept."""
    known = {*OBJECTS, *(m for m in MANIPULATORS if MANIPULATORS[m].kind == "tool")}
    lines = [ln for ln in (src / "descData.txt").read_text().splitlines()
             if len(ln.split()) > 1 and ln.split()[1] in known]
    dst.mkdir(parents=True, exist_ok=True)
    (dst / "descData.txt").write_text("\n".join(lines) + "\n")
    shutil.copyfile(src / "descData_header.txt", dst / "descData_header.txt")
    return len(lines)
