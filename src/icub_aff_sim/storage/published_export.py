"""The published plain-text formats, written from any run (the inverse of published.py's and published2016.py's imports)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.errors import DatasetError
from ..core.io import atomic_write_bytes, make_dirs
from ..core.names import MANIPULATORS, NETWORK_DESCRIPTORS, OBJECTS, TOOLS, Action
from .published import SHAPE_TO_ID
from .published2016 import DESC_2016_COLUMNS, read_views2016
from .rundir import (
    DESC_2016,
    DESC_2016_HEADER,
    EFF_2016,
    HAND_DESC,
    HAND_EFF,
    PUBLISHED_FILES,
    TOOL_DESC,
    TOOL_EFF,
    RunDir,
    check_output_dir,
)
from .schema import VIEW_SET_COLUMN, ok_trials, read_views


@dataclass
class ExportSummary:
    """What export_published wrote, and what it had to leave out."""

    out_dir: Path
    files: list[Path] = field(default_factory=list)
    hand_trials: int = 0
    tool_trials: int = 0
    notes: list[str] = field(default_factory=list)


def _fmt(x: float) -> str:
    return repr(float(x))  # shortest text that reads back to the same double


def export_published(run_dir: Path, out_dir: Path, overwrite: bool = False) -> ExportSummary:
    """Write any run in the published plain-text format into ``out_dir``.

    Writes cont_desc_noheader.txt and cont_eff_noheader.txt for hand postures, and
    tool_cont_desc_noheader.txt and tool_cont_eff_noheader.txt for tools, each pair
    only when the run has views or ok trials of that kind. Each descriptor file holds
    its manipulators' views, then the objects' views (those of its view set), ids per
    docs/reference.md section 2. Only ok trials are written. Our runs do not record image
    positions, so the u, v pixel columns (initU initV finalU finalV) are written as 0.
    Shapes without a published id (ycup, say) cannot be written; they and their trials
    are left out and listed in the summary's notes. Numbers are written with full
    precision, so import_published(export_published(run)) reproduces the run's numbers.

    Existing files in ``out_dir`` are not overwritten unless ``overwrite`` is set.
    """
    run = run_dir if isinstance(run_dir, RunDir) else RunDir(Path(run_dir))
    out_dir = Path(out_dir)
    check_output_dir(out_dir)
    views_path = run.views_table
    if not views_path.exists():
        raise DatasetError(f"{run.root} has no views table ({views_path})")
    views = read_views(views_path)
    trials = run.trials()
    summary = ExportSummary(out_dir)
    existing = [f for f in PUBLISHED_FILES if (out_dir / f).exists()]
    if existing and not overwrite:
        raise DatasetError(f"{out_dir} already holds {', '.join(existing)}: refusing to "
                           "overwrite (choose another --out, or --force)")

    shapes = views.column("shape").to_pylist()
    view_ids = views.column("view").to_pylist()
    sets = (views.column(VIEW_SET_COLUMN).to_pylist() if VIEW_SET_COLUMN in views.column_names
            else [""] * len(shapes))
    values = np.column_stack([views.column(d).to_numpy(zero_copy_only=False)
                              for d in NETWORK_DESCRIPTORS])
    unknown = sorted({s for s in shapes if s not in SHAPE_TO_ID})
    if unknown:
        summary.notes.append(f"views of {', '.join(unknown)} left out: no published id")

    ok_rows = ok_trials(trials).to_pylist()
    skipped = [r for r in ok_rows if r["manipulator"] not in SHAPE_TO_ID
               or r["object"] not in SHAPE_TO_ID]
    ok_rows = [r for r in ok_rows if r["manipulator"] in SHAPE_TO_ID and r["object"] in SHAPE_TO_ID]
    no_position = 0
    for r in ok_rows:
        if not all(math.isfinite(r[c]) for c in ("init_x", "init_y", "final_x", "final_y")):
            # a trial that kept only its effect: write it as a move from (0, 0)
            r["init_x"], r["init_y"], r["final_x"], r["final_y"] = 0.0, 0.0, r["dx"], r["dy"]
            no_position += 1
    if no_position:
        summary.notes.append(f"{no_position} trials without initial/final positions written "
                             "as moves from (0, 0)")
    if skipped:
        names = sorted({r["object"] for r in skipped} | {r["manipulator"] for r in skipped}
                       - set(SHAPE_TO_ID))
        summary.notes.append(f"{len(skipped)} trials with {', '.join(names)} left out: "
                             "no published id")

    files = {"hand": (HAND_DESC, HAND_EFF), "tool": (TOOL_DESC, TOOL_EFF)}
    for kind, (desc_name, eff_name) in files.items():
        manips = [m.name for m in MANIPULATORS.values() if m.kind == kind]
        kind_trials = [r for r in ok_rows if r["manipulator"] in manips]
        if not kind_trials and not any(s in manips for s in shapes):
            continue
        order = sorted(
            (i for i, s in enumerate(shapes) if s in SHAPE_TO_ID and sets[i] in ("", kind)
             and (s in manips or s in OBJECTS)),
            key=lambda i: (shapes[i] in OBJECTS, SHAPE_TO_ID[shapes[i]], view_ids[i]),
        )
        desc_lines = [" ".join([str(SHAPE_TO_ID[shapes[i]]), *(_fmt(v) for v in values[i])])
                      for i in order]
        eff_lines = [" ".join([str(SHAPE_TO_ID[r["manipulator"]]), str(SHAPE_TO_ID[r["object"]]),
                               r["action"], _fmt(r["init_x"]), _fmt(r["init_y"]), "0", "0",
                               _fmt(r["final_x"]), _fmt(r["final_y"]), "0", "0"])
                     for r in kind_trials]
        for name, lines in ((desc_name, desc_lines), (eff_name, eff_lines)):
            path = out_dir / name
            atomic_write_bytes(path, "".join(line + "\n" for line in lines).encode())
            summary.files.append(path)
        setattr(summary, f"{kind}_trials", len(kind_trials))
    if not summary.files:
        raise DatasetError(f"{run.root} has neither views nor ok trials of hands or tools to export")
    return summary




def export_published_2016(run_dir: Path, out_dir: Path, overwrite: bool = False) -> ExportSummary:
    """Write a run's tool trials in the 2016 tool dataset's layout into ``out_dir``.

    One ``<tool>/<object>/<action>/effData.txt`` per cell with ok trials of a built-in
    tool, each row in the 2017 tool file's format ``tool object actionID initX initY 0 0
    finalX finalY 0 0`` (the folder's names repeated, so a row read alone stays whole; u,
    v written as 0, which runs do not record), in trial-id order. ``descData.txt`` (+ its
    header) holds the run's views2016 table when it has one (a 2016 import): the 13
    paper descriptors of a run's views are not that dataset's descriptors and are never
    written as them. Hand trials and generated tools are left out and listed in the notes;
    numbers are written with full precision, so importing the folder gives the same rows.
    Existing files in ``out_dir`` are not overwritten unless ``overwrite`` is set.
    """
    run = run_dir if isinstance(run_dir, RunDir) else RunDir(Path(run_dir))
    out_dir = Path(out_dir)
    check_output_dir(out_dir)
    summary = ExportSummary(out_dir)
    rows = ok_trials(run.trials()).to_pylist()
    tool_rows = [r for r in rows if r["manipulator"] in TOOLS and r["object"] in OBJECTS]
    left = len(rows) - len(tool_rows)
    if left:
        names = sorted({r["manipulator"] for r in rows if r["manipulator"] not in TOOLS})
        summary.notes.append(f"{left} ok trials of {', '.join(names) or 'other objects'} left out: "
                             "the 2016 layout holds the stick, rake and hook")
    if not tool_rows:
        raise DatasetError(f"{run.root} has no ok trials of the stick, rake or hook to export "
                           "in the 2016 layout")
    cells: dict[tuple[str, str, str], list[str]] = {}
    for r in tool_rows:
        x0, y0, x1, y1 = (r[c] for c in ("init_x", "init_y", "final_x", "final_y"))
        if not all(math.isfinite(v) for v in (x0, y0, x1, y1)):
            x0, y0, x1, y1 = 0.0, 0.0, r["dx"], r["dy"]  # a trial that kept only its effect
        cells.setdefault((r["manipulator"], r["object"], r["action"]), []).append(" ".join(
            [r["manipulator"], r["object"], str(Action.parse(r["action"]).value), _fmt(x0),
             _fmt(y0), "0", "0", _fmt(x1), _fmt(y1), "0", "0"]))
    targets = {out_dir / t / o / a / EFF_2016: lines for (t, o, a), lines in cells.items()}
    desc = None
    if run.views2016_table.exists():
        views = read_views2016(run.views2016_table)
        columns = [views.column(c).to_pylist() for c in ("shape", *DESC_2016_COLUMNS)]
        desc = ["desc " + " ".join([row[0], *(_fmt(v) for v in row[1:])]) for row in zip(*columns, strict=True)]
        targets[out_dir / DESC_2016] = desc
        targets[out_dir / DESC_2016_HEADER] = [
            " ".join(['"desc"', "objectName", *DESC_2016_COLUMNS])]
    else:
        summary.notes.append(f"no {DESC_2016} written: the run has no 2016 descriptors (its views' "
                             "13 descriptors are defined differently)")
    existing = [p for p in targets if p.exists()]
    if existing and not overwrite:
        raise DatasetError(f"{out_dir} already holds {existing[0].relative_to(out_dir)}"
                           f"{f' and {len(existing) - 1} more' if len(existing) > 1 else ''}: "
                           "refusing to overwrite (choose another --out, or --force)")
    for path, lines in targets.items():
        make_dirs(path.parent)
        atomic_write_bytes(path, "".join(line + "\n" for line in lines).encode())
        summary.files.append(path)
    summary.tool_trials = len(tool_rows)
    return summary


__all__ = ["ExportSummary", "export_published", "export_published_2016"]
