"""The published plain-text format of the 2017 dataset: its ids, parsing, and import into a run.

The published hand-posture dataset folder (docs/reference.md section 9) holds, among others:

- ``cont_desc_noheader.txt`` / ``tool_cont_desc_noheader.txt``: one view per line,
  ``ID d1 .. d12`` (the 12 network descriptors, no convexityDefects);
- ``cont_eff_noheader.txt`` / ``tool_cont_eff_noheader.txt``: one trial per line,
  ``manipulatorID objectID actionName initX initY initU initV finalX finalY finalU finalV``
  (x, y in the root frame [m], u, v image pixels [px]).

Ids follow docs/reference.md section 2 (core/names.py). Import writes a run directory
(trials part file, views table, manifest) that every later stage reads like a simulated
run; published_export.py writes those four files from any run, so the original MATLAB
code can read it.

An object may be described in both the hand and the tool file by different views
(the two sets were recorded a year apart). Such views keep which file they came from
in the views table's ``view_set`` column, and the affordance table pairs a hand trial
only with the hand file's object views (a tool trial with the tool file's). Identical
views in both files are stored once.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow as pa

from ..core.errors import DatasetError, UnknownNameError
from ..core.names import DESCRIPTORS, MANIPULATORS, NETWORK_DESCRIPTORS, OBJECTS, Action
from .manifest import Manifest
from .rundir import EFF_2016, HAND_DESC, HAND_EFF, PUBLISHED_FILES, TOOL_DESC, TOOL_EFF, RunDir
from .schema import VIEW_SET_COLUMN, trials_table
from .tables import write_views

TRIALS_PART_STAMP = "published"  # RUN/trials/part-published.parquet

#: published numeric id -> our shape name (manipulators 1-3 and 8-10, objects 4-7)
ID_TO_SHAPE: dict[int, str] = {
    **{m.published_id: m.name for m in MANIPULATORS.values()},
    **{o.published_id: o.name for o in OBJECTS.values() if o.published_id is not None},
}
SHAPE_TO_ID: dict[str, int] = {name: i for i, name in ID_TO_SHAPE.items()}

_DESC_FORMAT = "13 numbers `ID d1..d12`"
_EFF_FORMAT = ("11 fields `manipulatorID objectID actionName initX initY initU initV "
               "finalX finalY finalU finalV`")


@dataclass
class ImportSummary:
    """What import_published wrote: trial and view counts, and notes for the user."""

    run_dir: Path
    hand_trials: int = 0
    tool_trials: int = 0
    views: dict[str, int] = field(default_factory=dict)
    views2016: dict[str, int] = field(default_factory=dict)  # the 2016 dataset's own descriptors
    layout: str = "2017"
    notes: list[str] = field(default_factory=list)


# --- parsing --------------------------------------------------------------------------

def finite_number(token: str) -> float:
    value = float(token)  # raises ValueError
    if not math.isfinite(value):
        raise ValueError(token)
    return value


def _shape_id(token: str) -> int:
    value = float(token)
    if not value.is_integer():
        raise ValueError(token)
    return int(value)


def records(path: Path, fields: int, expected: str):
    """(where, tokens, line number) per non-blank line of ``path``, each line checked to have ``fields``
    whitespace-separated fields (else refused with file:line and ``expected``)."""
    for number, line in nonblank_lines(path):
        tokens = line.split()
        where = f"{path.name}:{number}"
        if len(tokens) != fields:
            raise DatasetError(f"{where}: expected {expected}, got {len(tokens)} fields: "
                               f"{line.strip()[:80]!r}")
        yield where, tokens, number


def nonblank_lines(path: Path):
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise DatasetError(f"cannot read {path}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise DatasetError(f"{path} is not a text file") from None
    for number, line in enumerate(text.splitlines(), start=1):
        if line.strip():
            yield number, line


def _known_ids() -> str:
    return ", ".join(f"{i} {name}" for i, name in sorted(ID_TO_SHAPE.items()))


def parse_descriptors(path: Path) -> list[tuple[str, list[float]]]:
    """(shape, 12 descriptors) per view line of a ``*cont_desc_noheader.txt`` file, in
    file order. A malformed line is refused with file:line and what was expected."""
    rows = []
    for where, tokens, _ in records(path, 13, _DESC_FORMAT):
        try:
            shape_id = _shape_id(tokens[0])
        except ValueError:
            raise DatasetError(f"{where}: expected {_DESC_FORMAT}, got ID {tokens[0]!r}, "
                               "not an integer") from None
        if shape_id not in ID_TO_SHAPE:
            raise DatasetError(f"{where}: unknown shape ID {shape_id}; known IDs: {_known_ids()}")
        values = []
        for k, token in enumerate(tokens[1:], start=1):
            try:
                values.append(finite_number(token))
            except ValueError:
                raise DatasetError(f"{where}: expected {_DESC_FORMAT}, got {token!r} as "
                                   f"d{k}, not a finite number") from None
        rows.append((ID_TO_SHAPE[shape_id], values))
    return rows


@dataclass(frozen=True)
class PublishedTrial:
    manipulator: str
    object: str
    action: str
    init_x: float
    init_y: float
    final_x: float
    final_y: float
    line: int


def parse_effects(path: Path) -> list[PublishedTrial]:
    """One PublishedTrial per line of a ``*cont_eff_noheader.txt`` file, in file order.
    u, v pixel columns are read (checked) but not kept."""
    trials = []
    for where, tokens, number in records(path, 11, _EFF_FORMAT):
        ids = []
        for label, token in (("manipulatorID", tokens[0]), ("objectID", tokens[1])):
            try:
                ids.append(_shape_id(token))
            except ValueError:
                raise DatasetError(f"{where}: expected {_EFF_FORMAT}, got {label} {token!r}, "
                                   "not an integer") from None
        m, o = (ID_TO_SHAPE.get(i) for i in ids)
        if m not in MANIPULATORS:
            raise DatasetError(f"{where}: manipulatorID {ids[0]} is not a hand posture or tool; "
                               f"known IDs: {_known_ids()}")
        if o not in OBJECTS:
            raise DatasetError(f"{where}: objectID {ids[1]} is not an object; "
                               f"known IDs: {_known_ids()}")
        try:
            action = Action.parse(tokens[2]).label
        except UnknownNameError as exc:
            raise DatasetError(f"{where}: {exc}") from None
        values = []
        for label, token in zip(("initX", "initY", "initU", "initV", "finalX", "finalY",
                                 "finalU", "finalV"), tokens[3:], strict=True):
            try:
                values.append(finite_number(token))
            except ValueError:
                raise DatasetError(f"{where}: expected {_EFF_FORMAT}, got {token!r} as {label}, "
                                   "not a finite number") from None
        trials.append(PublishedTrial(m, o, action, values[0], values[1], values[4], values[5],
                                     number))
    return trials


# --- import ---------------------------------------------------------------------------

def file_digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def views_rows(parts: dict[str, list[tuple[str, list[float]]]]) -> tuple[list[dict], bool]:
    """View rows from the parsed hand/tool descriptor files; objects with different
    views in the two files are tagged with their view set."""
    by_shape: dict[str, dict[str, list[list[float]]]] = {}
    for view_set, rows in parts.items():
        for shape, values in rows:
            by_shape.setdefault(shape, {}).setdefault(view_set, []).append(values)
    out, tagged = [], False
    for shape in ID_TO_SHAPE.values():
        sets = by_shape.get(shape)
        if not sets:
            continue
        if len(sets) == 2 and sets["hand"] == sets["tool"]:
            sets = {"": sets["hand"]}
        elif len(sets) == 1:
            sets = {"": next(iter(sets.values()))}
        else:
            tagged = True
        view = 0
        for view_set in ("", "hand", "tool"):
            for values in sets.get(view_set, []):
                row = {"shape": shape, "view": view, VIEW_SET_COLUMN: view_set,
                       "convexity_defects": 0.0}
                row.update(zip(NETWORK_DESCRIPTORS, values, strict=True))
                out.append(row)
                view += 1
    return out, tagged


def published_views_table(rows: list[dict], tagged: bool) -> pa.Table:
    columns = {
        "shape": pa.array([r["shape"] for r in rows], pa.string()),
        "view": pa.array([r["view"] for r in rows], pa.int32()),
    }
    for name in DESCRIPTORS:
        columns[name] = pa.array([float(r[name]) for r in rows], pa.float64())
    if tagged:
        columns[VIEW_SET_COLUMN] = pa.array([r[VIEW_SET_COLUMN] for r in rows], pa.string())
    return pa.table(columns)


def trial_rows(trials: list[PublishedTrial], kind: str) -> list[dict]:
    width = max(4, len(str(len(trials))))
    reps: dict[tuple[str, str, str], int] = {}
    rows = []
    for i, t in enumerate(trials, start=1):
        cell = (t.manipulator, t.object, t.action)
        reps[cell] = reps.get(cell, -1) + 1
        rows.append({
            "trial_id": f"pub-{kind}-{i:0{width}d}",
            "manipulator": t.manipulator, "object": t.object, "action": t.action,
            "repetition": reps[cell], "seed": 0, "status": "ok", "reason": "",
            "init_x": t.init_x, "init_y": t.init_y, "final_x": t.final_x, "final_y": t.final_y,
            "dx": t.final_x - t.init_x, "dy": t.final_y - t.init_y, "touched": True,
            "object_yaw": math.nan, "friction": math.nan, "mass": math.nan, "sim_time": math.nan,
        })
    return rows


def import_published(src_dir: Path, run_dir: Path) -> ImportSummary:
    """Import the published dataset folder ``src_dir`` into the run directory ``run_dir``.

    Reads the hand files (cont_desc_noheader.txt, cont_eff_noheader.txt) and, when
    present, the tool files (tool_*); either pair may be missing, not both, and a pair
    is both files or neither. Writes RUN/trials/part-published.parquet (status ok,
    dx = finalX - initX, dy = finalY - initY [m], trial ids pub-hand-0001, pub-tool-0001
    in file order, seed 0, touched True, repetition = index within its
    (manipulator, object, action) cell, unknown numeric columns NaN; the u, v pixel
    columns are not kept), RUN/views/views.parquet (+ .csv; convexity_defects = 0, view
    ids per shape in file order, hand file first) and RUN/manifest.json, holding RUN's
    writer's lock.

    A ``run_dir`` that already holds another run (or anything but an earlier import of
    the very same files) is refused. Malformed lines raise DatasetError naming
    file:line and the expected format.
    """
    src_dir = Path(src_dir)
    run = run_dir if isinstance(run_dir, RunDir) else RunDir(Path(run_dir))
    if not src_dir.is_dir():
        what = "is a file, not a folder" if src_dir.exists() else "does not exist"
        raise DatasetError(f"{src_dir} {what} (expected the published dataset folder "
                           f"with {HAND_DESC} and {HAND_EFF})")
    summary = ImportSummary(run.root)
    pairs = {}
    for kind, desc, eff in (("hand", HAND_DESC, HAND_EFF), ("tool", TOOL_DESC, TOOL_EFF)):
        have = [(src_dir / f).is_file() for f in (desc, eff)]
        if all(have):
            pairs[kind] = (src_dir / desc, src_dir / eff)
        elif any(have):
            missing = eff if have[0] else desc
            raise DatasetError(f"{src_dir} has {desc if have[0] else eff} but not {missing}")
        else:
            summary.notes.append(f"no {kind} files ({desc}, {eff}) in {src_dir}: "
                                 f"imported the {'tool' if kind == 'hand' else 'hand'} part only")
    if not pairs:
        raise DatasetError(f"{src_dir} holds none of the published files "
                           f"({', '.join(PUBLISHED_FILES)})")

    digests = {p.name: file_digest(p) for pair in pairs.values() for p in pair}
    config_hash = hashlib.sha256(json.dumps(digests, sort_keys=True).encode()).hexdigest()
    run.check_claim(Manifest(kind="published", experiment="published", config_hash=config_hash,
                             trials=0), "an import")
    descriptors, rows = {}, []
    for kind, (desc, eff) in pairs.items():
        descriptors[kind] = parse_descriptors(desc)
        trials = parse_effects(eff)
        described = {shape for shape, _ in descriptors[kind]}
        for t in trials:
            for shape in (t.manipulator, t.object):
                if shape not in described:
                    raise DatasetError(f"{eff.name}:{t.line}: {shape} (ID {SHAPE_TO_ID[shape]}) "
                                       f"has no views in {desc.name}")
        rows += trial_rows(trials, kind)
        setattr(summary, f"{kind}_trials", len(trials))
    view_rows, tagged = views_rows(descriptors)
    for r in view_rows:
        summary.views[r["shape"]] = summary.views.get(r["shape"], 0) + 1
    if tagged:
        summary.notes.append("some objects have different views in the hand and tool files: "
                             "each kind of trial is paired with the views of its own file")

    manifest = Manifest(
        kind="published", experiment="published", config_hash=config_hash,
        trials=summary.hand_trials + summary.tool_trials,
        source={"dir": str(src_dir.resolve()), "files": digests,
                "trials": {"hand": summary.hand_trials, "tool": summary.tool_trials},
                "views": summary.views},
    )
    table = trials_table(rows)
    with run.lock("import-published"):  # only once everything parsed: a bad file writes nothing
        run.claim(manifest, "an import")
        run.write_trials_part(table, TRIALS_PART_STAMP)
        write_views(published_views_table(view_rows, tagged), run.views_dir)
    return summary


def effects_files_2016(path: Path) -> list[Path]:
    """Every 2016-layout effects file (``effData.txt``) under the folder ``path``, at any
    depth (published2016.py refuses those not at ``<tool>/<object>/<action>/``), sorted."""
    return sorted(p for p in Path(path).rglob(EFF_2016) if p.is_file())


def folder_layout(path: Path) -> str | None:
    """Which published layout the folder ``path`` holds: ``"2017"`` (the hand-posture
    dataset's files at its top: an effects file, or only descriptor files), ``"2016"``
    (the tool dataset's ``<tool>/<object>/<action>/effData.txt``), ``"both"`` (2017
    effects files beside 2016 folders: the caller asks which), or None (neither)."""
    path = Path(path)
    has_2016 = bool(effects_files_2016(path))
    has_2017_effects = any((path / f).is_file() for f in (HAND_EFF, TOOL_EFF))
    if has_2016:
        return "both" if has_2017_effects else "2016"
    if any((path / f).is_file() for f in PUBLISHED_FILES):
        return "2017"
    return None


def real_source(path: Path) -> str:
    """What ``reproduce --real PATH`` names: ``"run"``, a run directory (trials/ and
    views/views.parquet, as import-published writes), or ``"published"``, a
    published-format folder of either layout (folder_layout); anything else is one line."""
    path = Path(path)
    given = RunDir(path)
    if given.trials_dir.is_dir() and given.views_table.exists():
        return "run"
    if not path.is_dir():
        what = "is a file" if path.exists() else "does not exist"
        raise DatasetError(f"--real {path} {what}: give a run directory (trials/, "
                           f"views/views.parquet) or a published-format folder ({HAND_DESC}, ...)")
    if folder_layout(path) is not None:
        return "published"
    raise DatasetError(f"--real {path} is neither a run directory (trials/, "
                       f"views/views.parquet) nor a published-format folder ({HAND_DESC}, ..., "
                       f"or <tool>/<object>/<action>/{EFF_2016})")


def check_real_path(path: Path) -> None:
    """``reproduce --real PATH``, checked before any work (:func:`real_source`)."""
    real_source(path)


__all__ = ["ID_TO_SHAPE", "ImportSummary", "PublishedTrial", "SHAPE_TO_ID", "check_real_path",
           "effects_files_2016", "file_digest", "finite_number", "folder_layout",
           "import_published", "nonblank_lines", "parse_descriptors", "parse_effects", "published_views_table",
           "real_source", "records", "trial_rows", "views_rows"]
