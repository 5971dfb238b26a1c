"""The 2016 tool dataset's layout: ``<tool>/<object>/<action>/effData.txt`` and its own descriptors, read into a run.

The 2016 iCub tool dataset (3 tools x 11 objects x 4 actions, about 10 repetitions;
docs/real-data.md, "The 2016 tool dataset") keeps one folder per cell. Its effects file
holds one trial per line in the row format of the 2017 tool file (``tool_exp.txt``):
``tool object action initX initY initU initV finalX finalY finalU finalV``; since the
folder already names the cell, a row may also give only the eight numbers. Tool and
object are our names or their published ids, the action its name or its id (1-4). A row
whose names contradict its folder is refused.

``descData.txt`` at the folder's top holds that dataset's own descriptors of each view
(rotated box, angle, hue histogram, shape ratios under its own definitions). They are
imported into a table of their own (RUN/views2016), which the learning never reads:
the 2017 learning reads only the views table of the 13 paper descriptors, which a 2016
folder fills only from a 2017 descriptor file beside its folders (``tool_cont_desc_noheader.txt``).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from ..core.errors import DatasetError, UnknownNameError
from ..core.io import atomic_write
from ..core.names import ACTION_NAMES, OBJECTS, TOOLS, Action
from .manifest import Manifest
from .published import (
    SHAPE_TO_ID,
    TRIALS_PART_STAMP,
    ImportSummary,
    PublishedTrial,
    effects_files_2016,
    file_digest,
    finite_number,
    folder_layout,
    import_published,
    nonblank_lines,
    parse_descriptors,
    published_views_table,
    trial_rows,
    views_rows,
)
from .rundir import DESC_2016, DESC_2016_HEADER, EFF_2016, HAND_DESC, TOOL_DESC, RunDir
from .schema import read_table, trials_table
from .tables import write_views

_SHAPE_RATIOS = ("area", "convexity", "eccentricity", "compactness", "circleness", "squareness",
                 "elongatedness")
#: The numeric columns of descData.txt, as descData_header.txt names them: the whole
#: silhouette's rotated box, angle, special point, 16-bin hue histogram and shape ratios,
#: then the ratios of its top and bottom halves.
DESC_2016_COLUMNS: tuple[str, ...] = (
    *(f"objDesc.{c}" for c in ("roi_x", "roi_y", "roi_width", "roi_height", "angle",
                               "special_point_x", "special_point_y")),
    *(f"objDesc.hist[{i}]" for i in range(16)),
    *(f"objDesc.{c}" for c in _SHAPE_RATIOS),
    *(f"{part}.{c}" for part in ("objTopDesc", "objBottomDesc")
      for c in ("roi_x", "roi_y", *_SHAPE_RATIOS)),
)
VIEWS2016_COLUMNS: tuple[str, ...] = ("shape", "view", *DESC_2016_COLUMNS)
TRIAL_KIND = "2016"  # trial ids pub-2016-0001, ...

_POSITIONS = ("initX", "initY", "initU", "initV", "finalX", "finalY", "finalU", "finalV")
_ROW_FORMAT = ("11 fields `tool object action initX initY initU initV finalX finalY finalU "
               "finalV` or the 8 numbers alone")
_DESC_FORMAT = f"`desc objectName` and {len(DESC_2016_COLUMNS)} numbers (descData_header.txt)"
_LAYOUT = f"<tool>/<object>/<action>/{EFF_2016}"


def _known(kind: str, names) -> str:
    return f"known {kind}s: {', '.join(names)}"


def _rel(src: Path, path: Path) -> str:
    return path.relative_to(src).as_posix()


def effect_folders(src: Path) -> list[tuple[str, str, str, Path]]:
    """(tool, object, action, effects file) of every cell folder under ``src``, in the
    order of core.names (tools, objects, actions). A file not three folders deep, or a
    folder name that is not a tool, object or action, is refused naming it."""
    src = Path(src)
    cells = []
    for path in effects_files_2016(src):
        parts = path.relative_to(src).parts[:-1]
        if len(parts) != 3:
            raise DatasetError(f"{_rel(src, path)}: expected {_LAYOUT}, 3 folders deep")
        for kind, name, known in zip(("tool", "object", "action"), parts,
                                     (TOOLS, OBJECTS, ACTION_NAMES), strict=True):
            if name not in known:
                raise DatasetError(f"{_rel(src, path)}: unknown {kind} folder {name!r}; "
                                   f"{_known(kind, known)}")
        cells.append((*parts, path))
    tools, objects = list(TOOLS), list(OBJECTS)
    return sorted(cells, key=lambda c: (tools.index(c[0]), objects.index(c[1]),
                                        ACTION_NAMES.index(c[2])))


def _named(token: str, table) -> str | None:
    """Our name for a row's tool or object token (a name, or its published id)."""
    if token in table:
        return token
    by_id = {str(i): name for name, i in SHAPE_TO_ID.items() if name in table}
    return by_id.get(token)


def parse_effects_2016(path: Path, tool: str, obj: str, action: str, where_prefix: str = ""
                       ) -> list[PublishedTrial]:
    """One PublishedTrial per row of the cell folder's effects file, in file order; the
    u, v pixel columns are checked, not kept. An empty file, a malformed row or one that
    names another cell than its folder is refused with file:line."""
    name = where_prefix or path.name
    trials = []
    for number, line in nonblank_lines(path):
        tokens = line.split()
        where = f"{name}:{number}"
        if len(tokens) == 11:
            given = (_named(tokens[0], TOOLS), _named(tokens[1], OBJECTS))
            for label, token, ours, folder in (("tool", tokens[0], given[0], tool),
                                               ("object", tokens[1], given[1], obj)):
                if ours is None:
                    raise DatasetError(f"{where}: unknown {label} {token!r}; "
                                       f"{_known(label, TOOLS if label == 'tool' else OBJECTS)}")
                if ours != folder:
                    raise DatasetError(f"{where}: the row's {label} is {ours}, its folder's "
                                       f"{folder} ({_LAYOUT})")
            try:
                row_action = Action.parse(tokens[2]).label
            except UnknownNameError as exc:
                raise DatasetError(f"{where}: {exc}") from None
            if row_action != action:
                raise DatasetError(f"{where}: the row's action is {row_action}, its folder's "
                                   f"{action} ({_LAYOUT})")
            numbers = tokens[3:]
        elif len(tokens) == 8:
            numbers = tokens
        else:
            raise DatasetError(f"{where}: expected {_ROW_FORMAT}, got {len(tokens)} fields: "
                               f"{line.strip()[:80]!r}")
        values = []
        for label, token in zip(_POSITIONS, numbers, strict=True):
            try:
                values.append(finite_number(token))
            except ValueError:
                raise DatasetError(f"{where}: expected {_ROW_FORMAT}, got {token!r} as {label}, "
                                   "not a finite number") from None
        trials.append(PublishedTrial(tool, obj, action, values[0], values[1], values[4],
                                     values[5], number))
    if not trials:
        raise DatasetError(f"{name} is empty: expected one trial per line ({_ROW_FORMAT})")
    return trials


def parse_descriptors_2016(path: Path) -> list[tuple[str, list[float]]]:
    """(shape, the 2016 dataset's 48 descriptor values) per view line of ``descData.txt``,
    in file order; a line may start with the dataset's ``desc`` tag. A malformed line or
    a shape that is not a tool or object is refused with file:line."""
    known = [*TOOLS, *OBJECTS]
    rows = []
    for number, line in nonblank_lines(path):
        tokens = line.split()
        if tokens and tokens[0] == "desc":
            tokens = tokens[1:]
        where = f"{path.name}:{number}"
        if len(tokens) != len(DESC_2016_COLUMNS) + 1:
            raise DatasetError(f"{where}: expected {_DESC_FORMAT}, got {len(tokens)} fields "
                               "after the tag")
        if tokens[0] not in known:
            raise DatasetError(f"{where}: unknown shape {tokens[0]!r}; known shapes: "
                               f"{', '.join(known)}")
        values = []
        for column, token in zip(DESC_2016_COLUMNS, tokens[1:], strict=True):
            try:
                values.append(finite_number(token))
            except ValueError:
                raise DatasetError(f"{where}: got {token!r} as {column}, not a finite "
                                   "number") from None
        rows.append((tokens[0], values))
    return rows


def _check_header(path: Path) -> None:
    tokens = [t.strip('"') for t in path.read_text(encoding="utf-8", errors="replace").split()]
    if tuple(tokens[2:]) != DESC_2016_COLUMNS:
        raise DatasetError(f"{path.name}: its columns are not the 2016 dataset's "
                           f"(`\"desc\" objectName {' '.join(DESC_2016_COLUMNS[:3])} ...`, "
                           f"{len(DESC_2016_COLUMNS)} numbers)")


def views2016_table(rows: list[tuple[str, list[float]]]) -> pa.Table:
    """The views2016 table: shape, view (per shape, in file order) and the 48 columns."""
    view: dict[str, int] = {}
    ids = []
    for shape, _ in rows:
        ids.append(view.get(shape, 0))
        view[shape] = ids[-1] + 1
    columns = {"shape": pa.array([s for s, _ in rows], pa.string()),
               "view": pa.array(ids, pa.int32())}
    for k, name in enumerate(DESC_2016_COLUMNS):
        columns[name] = pa.array([v[k] for _, v in rows], pa.float64())
    return pa.table(columns)


def read_views2016(path: Path) -> pa.Table:
    """Read a views2016 table (Parquet), checking its columns."""
    return read_table(path, VIEWS2016_COLUMNS, "views2016",
                      unreadable="cannot read the 2016 descriptor table")


def import_published_2016(src_dir: Path, run_dir: Path) -> ImportSummary:
    """Import a 2016-layout folder into the run directory ``run_dir``.

    Writes RUN/trials/part-published.parquet (one row per effects-file row, ids
    pub-2016-0001 in the order of effect_folders, repetition = index in its cell file,
    the rest as import_published), RUN/views2016/views2016.parquet from ``descData.txt``
    when the folder has one, RUN/views/views.parquet only from a 2017 descriptor file
    beside the folders (tool_cont_desc_noheader.txt, cont_desc_noheader.txt), and
    RUN/manifest.json. Everything is parsed before anything is written: a bad folder
    writes nothing.
    """
    src = Path(src_dir)
    run = run_dir if isinstance(run_dir, RunDir) else RunDir(Path(run_dir))
    if not src.is_dir():
        what = "is a file, not a folder" if src.exists() else "does not exist"
        raise DatasetError(f"{src} {what} (expected a 2016 tool-dataset folder, {_LAYOUT})")
    cells = effect_folders(src)
    if not cells:
        raise DatasetError(f"{src} holds no {_LAYOUT}: not a 2016 tool-dataset folder")
    summary = ImportSummary(run.root, layout="2016")
    trials: list[PublishedTrial] = []
    for tool, obj, action, path in cells:
        trials += parse_effects_2016(path, tool, obj, action, _rel(src, path))
    desc2016 = src / DESC_2016
    rows2016 = []
    if desc2016.is_file():
        if (src / DESC_2016_HEADER).is_file():
            _check_header(src / DESC_2016_HEADER)
        rows2016 = parse_descriptors_2016(desc2016)
    else:
        summary.notes.append(f"no {DESC_2016} in {src}: no 2016 descriptors imported")
    parts = {kind: parse_descriptors(src / name)
             for kind, name in (("hand", HAND_DESC), ("tool", TOOL_DESC)) if (src / name).is_file()}
    view_rows, tagged = views_rows(parts) if parts else ([], False)
    if not view_rows:
        summary.notes.append("no 2017 descriptor file beside the folders: the run has no views "
                             "of the 13 paper descriptors, so it cannot be learned from")
    else:
        described = {r["shape"] for r in view_rows}
        lacking = sorted({s for t in trials for s in (t.manipulator, t.object)} - described,
                         key=[*TOOLS, *OBJECTS].index)
        if lacking:
            summary.notes.append(f"no 2017 views of {', '.join(lacking)}: the learning leaves "
                                 "their trials out")

    files = [p for *_, p in cells] + [p for p in (desc2016, src / DESC_2016_HEADER,
                                                   src / HAND_DESC, src / TOOL_DESC) if p.is_file()]
    digests = {_rel(src, p): file_digest(p) for p in files}
    config_hash = hashlib.sha256(json.dumps(digests, sort_keys=True).encode()).hexdigest()
    run.check_claim(Manifest(kind="published", experiment="published2016",
                             config_hash=config_hash, trials=0), "an import")
    summary.tool_trials = len(trials)
    for r in view_rows:
        summary.views[r["shape"]] = summary.views.get(r["shape"], 0) + 1
    for shape, _ in rows2016:
        summary.views2016[shape] = summary.views2016.get(shape, 0) + 1
    manifest = Manifest(
        kind="published", experiment="published2016", config_hash=config_hash,
        trials=len(trials),
        source={"dir": str(src.resolve()), "layout": "2016", "files": digests,
                "trials": {"hand": 0, "tool": len(trials)}, "views": summary.views,
                "views2016": summary.views2016},
    )
    table = trials_table(trial_rows(trials, TRIAL_KIND))
    with run.lock("import-published"):  # only once everything parsed: a bad folder writes nothing
        run.claim(manifest, "an import")
        run.write_trials_part(table, TRIALS_PART_STAMP)
        if view_rows:
            write_views(published_views_table(view_rows, tagged), run.views_dir)
        if rows2016:
            atomic_write(run.views2016_table,
                         lambda tmp: pq.write_table(views2016_table(rows2016), tmp))
    return summary


def import_any_published(src_dir: Path, run_dir: Path, layout: str | None = None
                         ) -> ImportSummary:
    """Import a published folder of either layout (``layout`` "2017" or "2016", or None:
    folder_layout detects it; a folder of both layouts needs ``layout``)."""
    src = Path(src_dir)
    if layout is None and src.is_dir():
        found = folder_layout(src)
        if found == "both":
            raise DatasetError(f"{src} holds both the 2017 effects files and 2016 {_LAYOUT} "
                               "folders: say which with --format 2017 or --format 2016")
        if found is None:
            raise DatasetError(f"{src} is neither a 2017 published folder ({HAND_DESC}, "
                               f"{TOOL_DESC}, ...) nor a 2016 tool-dataset folder ({_LAYOUT})")
        layout = found
    if layout == "2016":
        return import_published_2016(src, run_dir)
    return import_published(src, run_dir)


__all__ = ["DESC_2016_COLUMNS", "TRIAL_KIND", "VIEWS2016_COLUMNS", "effect_folders",
           "import_any_published", "import_published_2016", "parse_descriptors_2016",
           "parse_effects_2016", "read_views2016", "views2016_table"]
