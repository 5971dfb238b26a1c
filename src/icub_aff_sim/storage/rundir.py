"""The run directory's layout: every path inside a run, and the run's own state.

A run directory is what users keep, share and train on months later, so one class
owns it:

- **Layout**: every path inside a run is a property of :class:`RunDir` (``trials_dir``,
  ``views_table``, ``model(name)``, ...); no other module joins names onto a run's root.
  :class:`ViewsDir` and :class:`ToolsDir` are the layouts of its views and generated
  tools, and ``PUBLISHED_FILES`` the names in a published-format folder.
- **Manifest** (manifest.py): read, checked and written here, once per command.
- **Lock** (lock.py): :meth:`RunDir.lock` holds the writer's lock while a command writes.
- **Trials table**: read once per command (:meth:`RunDir.trials`), and kept current by
  :meth:`RunDir.write_trials_part`, so later stages of the same command reuse it.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow as pa

from ..core.errors import ConfigError, DatasetError
from ..core.io import atomic_write_bytes, atomic_write_json, make_dirs
from .lock import check_lock, writer_lock
from .manifest import Manifest
from .schema import read_trial_parts, write_part

#: The files of a published-format folder (docs/reference.md section 9): the hand
#: postures' descriptors and effects, and the tools' (published.py reads and writes them).
HAND_DESC = "cont_desc_noheader.txt"
HAND_EFF = "cont_eff_noheader.txt"
TOOL_DESC = "tool_cont_desc_noheader.txt"
TOOL_EFF = "tool_cont_eff_noheader.txt"
PUBLISHED_FILES = (HAND_DESC, HAND_EFF, TOOL_DESC, TOOL_EFF)
#: The files of a 2016 tool-dataset folder (docs/real-data.md): one effects file per
#: ``<tool>/<object>/<action>/`` folder, and the dataset's own descriptors at its top
#: (published2016.py reads them, published_export.py writes them).
EFF_2016 = "effData.txt"
DESC_2016 = "descData.txt"
DESC_2016_HEADER = "descData_header.txt"


class _At:
    """One path of a folder's layout: ``root / parts`` of the instance it is read from
    (a class attribute; reads like a property)."""

    def __init__(self, *parts: str, wrap: type | None = None):
        self.parts, self.wrap = parts, wrap

    def __get__(self, obj, owner=None):
        if obj is None:
            return self
        path = Path(obj.root, *self.parts)
        return path if self.wrap is None else self.wrap(path)


@dataclass(frozen=True)
class ViewsDir:
    """A folder of views, as ``imagine --out`` writes it and a run keeps it (RUN/views):
    ``views.parquet`` (+ ``.csv``), one PNG per view under a folder per shape, the
    imagination's stamp, the contact sheet and the views that could not be rendered."""

    root: Path
    table = _At("views.parquet")
    csv = _At("views.csv")
    stamp = _At("imagination.json")
    contact_sheet = _At("contact_sheet.png")
    errors = _At("view_errors.csv")

    @classmethod
    def of(cls, path: Path) -> ViewsDir:
        """The views of PATH: a run's (PATH/views) when PATH is a run holding them, else
        PATH itself as a views folder."""
        inner = RunDir(Path(path)).views
        return inner if inner.table.exists() else cls(Path(path))

    def png(self, shape: str, view: int) -> Path:
        return self.root / shape / f"{view:03d}.png"


@dataclass(frozen=True)
class ToolsDir:
    """A run's generated tool family (RUN/assets/tools): one MJCF per tool and the table
    of every candidate's parameters (accepted or rejected, with the reason)."""

    root: Path
    table = _At("family.csv")

    def model(self, name: str) -> Path:
        return self.root / f"{name}.xml"


@dataclass
class RunDir:
    """One run directory: the layout, the manifest, the lock and the trials table."""

    root: Path
    _trials: pa.Table | None = field(default=None, repr=False)
    _manifest: Manifest | None = field(default=None, repr=False)
    _manifest_raw: dict | None = field(default=None, repr=False)  # as on disk

    # layout
    manifest_path = _At("manifest.json")
    lock_path = _At(".lock")
    config_path = _At("config.toml")
    trials_dir = _At("trials")
    views = _At("views", wrap=ViewsDir)
    views_dir = _At("views")
    #: the 2016 tool dataset's own descriptors (never the 13 of the views table)
    views2016_table = _At("views2016", "views2016.parquet")
    affordances = _At("affordances.parquet")
    models_dir = _At("models")
    report_dir = _At("report")
    report = _At("report", "report.md")
    metrics = _At("report", "metrics.json")
    effects_figure = _At("report", "effects.png")
    clips_dir = _At("report", "clips")
    clips_index = _At("report", "clips", "clips.json")
    published_dir = _At("published")
    published2016_dir = _At("published2016")
    trajectories_dir = _At("trajectories")
    tools = _At("assets", "tools", wrap=ToolsDir)  # the run's generated tool family
    tools_dir = _At("assets", "tools")
    #: where ``reproduce --real`` imports a published-format folder
    imported_real = _At("real")

    def __post_init__(self) -> None:
        self.root = Path(self.root)

    def __fspath__(self) -> str:  # a RunDir is path-like: messages and Path(run) show its root
        return os.fspath(self.root)

    def __str__(self) -> str:
        return str(self.root)

    @property
    def views_table(self) -> Path:
        return self.views.table

    @property
    def imagination_stamp(self) -> Path:
        return self.views.stamp

    @property
    def contact_sheet(self) -> Path:
        return self.views.contact_sheet

    def model(self, name: str) -> Path:
        return self.models_dir / f"{name}.json"

    def figure(self, name: str) -> Path:
        """RUN/report/<name> (a figure or a file of the report)."""
        return self.report_dir / name

    def transfer_report(self, test: RunDir) -> Path:
        """RUN/report/transfer-<name of the test run>.json."""
        return self.report_dir / f"transfer-{test.name}.json"

    def clip(self, trial_id: str) -> Path:
        return self.clips_dir / f"{trial_id}.gif"

    @property
    def name(self) -> str:
        """The run's name: its folder's name."""
        return self.root.resolve().name

    def trial_parts(self) -> list[Path]:
        return sorted(self.trials_dir.glob("part-*.parquet"))

    def trials_part(self, stamp: str) -> Path:
        return self.trials_dir / f"part-{stamp}.parquet"

    def trajectory_parts(self) -> list[Path]:
        return sorted(self.trajectories_dir.glob("part-*.parquet"))

    def trajectories_part(self, stamp: str) -> Path:
        return self.trajectories_dir / f"part-{stamp}.parquet"

    # checks
    def check_writable(self, flag: str = "--out") -> None:
        """Refuse, before any work, a root that is a file or cannot be created or written."""
        check_output_dir(self.root, flag)

    def is_run(self) -> bool:
        return self.trials_dir.is_dir() or self.manifest_path.exists()

    def require_run(self, flag: str = "") -> RunDir:
        """Refuse a path that is not a run directory (with what to do instead); ``flag``
        names the option that gave it (``--train``), if any."""
        given = f"{flag} {self.root}" if flag else str(self.root)
        if not self.root.exists():
            raise DatasetError(f"{given} does not exist: give a run directory (one that "
                               "`icub-aff-sim collect` or `import-published` wrote)")
        if not self.root.is_dir():
            raise DatasetError(f"{given} is a file, not a run directory")
        if not self.trials_dir.is_dir():
            if any((self.root / f).exists() for f in PUBLISHED_FILES):
                raise DatasetError(f"{given} is a published-format folder, not a run: import it "
                                   f"first (icub-aff-sim import-published {self.root} --out RUN)")
            raise DatasetError(f"{given} is not a run directory (no trials/ folder); run "
                               "`icub-aff-sim collect` first")
        if self.manifest_path.exists():
            self.manifest()  # version checked on every open
        return self

    # manifest
    def manifest(self) -> Manifest | None:
        """The run's manifest (None when it has none); its version checked."""
        if self._manifest is None and self.manifest_path.exists():
            path = self.manifest_path
            try:
                raw = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                raise DatasetError(f"{path} is unreadable ({exc}); move it away or choose another "
                                   "--out") from None
            self._manifest = Manifest.from_json(raw, path)
            self._manifest_raw = raw
        return self._manifest

    def write_manifest(self, manifest: Manifest) -> None:
        atomic_write_json(self.manifest_path, manifest.as_json())
        self._manifest, self._manifest_raw = manifest, manifest.as_json()

    def claim(self, manifest: Manifest, what: str) -> None:
        """Make this directory a run of ``manifest``'s experiment, or check it already is.

        A directory holding another experiment (or trials without a manifest, or other
        files) is refused: runs are never mixed. ``what`` names the experiment for messages.
        """
        self.check_claim(manifest, what)
        # the manifest first: trials/ without one would be refused by every later claim
        if self._manifest_raw != manifest.as_json():  # new, upgraded or another package version
            self.write_manifest(manifest)
        make_dirs(self.trials_dir)

    def check_claim(self, manifest: Manifest, what: str) -> Manifest | None:
        """Refuse, writing nothing, what :meth:`claim` would refuse; the old manifest."""
        self.check_writable()
        old = self.manifest()
        if old is not None:
            if old.kind == manifest.kind == "published" and old.config_hash != manifest.config_hash:
                raise DatasetError(f"{self.root} already holds an import of other files (config "
                                   f"hash {old.config_hash[:12]}): choose another --out or delete it")
            if old.kind != manifest.kind or old.config_hash != manifest.config_hash:
                held = f"{old.kind} {old.experiment!r}, config hash {old.config_hash[:16]}"
                if manifest.kind == "published":
                    raise DatasetError(f"{self.root} already holds another run ({held}): choose "
                                       "another --out or delete it")
                raise ConfigError(
                    f"{self.root} holds a different experiment ({held}; this is {what}, "
                    f"{manifest.config_hash[:16]}): refusing to mix them: choose another --out"
                )
            if (old.simulator and manifest.simulator and old.simulator != manifest.simulator
                    and self.trial_parts()):
                raise ConfigError(
                    f"{self.root} holds trials of another simulator (its physics code, assets or "
                    f"MuJoCo/mink/icub-models changed since: {old.simulator}, now "
                    f"{manifest.simulator}): refusing to mix them: choose another --out, or delete "
                    f"{self.trials_dir} to simulate them again")
        elif self.trials_dir.exists():
            raise ConfigError(f"{self.root} has trials but no manifest.json; choose another --out")
        elif manifest.kind == "published" and self.root.is_dir() and any(
                p.name != self.lock_path.name for p in self.root.iterdir()):
            raise DatasetError(f"{self.root} is not empty and holds no run manifest.json: choose an "
                               "empty or new --out")
        return old

    def write_config(self, source: Path) -> None:
        data = Path(source).read_bytes()
        if not (self.config_path.is_file() and self.config_path.read_bytes() == data):
            atomic_write_bytes(self.config_path, data)

    # lock
    @contextmanager
    def lock(self, command: str = "") -> Iterator[str | None]:
        """Hold the writer's lock (lock.writer_lock); the root must be creatable."""
        self.check_writable()
        make_dirs(self.root)
        with writer_lock(self.lock_path, command) as stale:
            self._refuse_links()
            yield stale

    def writable(self, path: Path) -> Path:
        """``path`` inside the run, checked for writing by a command that does not hold
        the lock (a cached model, a figure): no part of it below the run's root is a
        symbolic link."""
        path = Path(path)
        try:
            parts = path.relative_to(self.root).parts
        except ValueError:
            return path  # not inside the run: the caller's own --out
        at = self.root
        for part in parts:
            at = at / part
            if at.is_symlink():
                raise DatasetError(f"{at} is a symbolic link: a run's files are never written "
                                   "through links; replace it with the folder or file itself")
        return path

    def _refuse_links(self) -> None:
        """A writer never writes through a symbolic link inside the run (one could point
        anywhere on a shared file system): refuse a run that holds one, before writing."""
        for folder, dirs, files in os.walk(self.root, followlinks=False):
            for name in sorted(dirs + files):
                path = Path(folder) / name
                if path.is_symlink():
                    raise DatasetError(f"{path} is a symbolic link: a run's files are never "
                                       "written through links; replace it with the folder or "
                                       "file itself (or copy the run) and run again")

    def check_lock(self) -> None:
        """Stop if this process's lock on the run was removed or replaced (lock.check_lock)."""
        check_lock(self.lock_path)

    # trials
    def trials(self) -> pa.Table:
        """The trials table, read once and kept current by write_trials_part."""
        if self._trials is None:
            self._trials = read_trial_parts(self.trial_parts())
        return self._trials

    def write_trials_part(self, table: pa.Table, stamp: str) -> Path:
        path = write_part(table, self.trials_part(stamp))
        if self._trials is not None:
            self._trials = read_trial_parts([], extra=[self._trials, table])
        return path


def as_run(run: RunDir | Path | str) -> RunDir:
    """``run`` as a RunDir (a RunDir is returned as it is, keeping what it has read)."""
    return run if isinstance(run, RunDir) else RunDir(Path(run))


def check_output_dir(path: Path, flag: str = "--out") -> None:
    """Refuse, in one line and before any work, an output folder that is a file or that
    cannot be created or written (probed with a temporary file, which root's permission
    bits would not tell: a read-only file system, /proc)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{flag} {path} is a file, not a directory")
    probe = path
    while not probe.exists() and probe != probe.parent:
        _check_link(probe, flag, path)
        probe = probe.parent
    if not probe.is_dir():
        raise ConfigError(f"{flag} {path} cannot be created: {probe} is a file")
    try:
        with tempfile.TemporaryFile(dir=probe):
            pass
    except OSError as exc:
        what = "is not writable" if probe == path else f"cannot be created in {probe}"
        raise ConfigError(f"{flag} {path} {what}: {exc.strerror or exc}") from None


def _check_link(probe: Path, flag: str, path: Path) -> None:
    """Refuse ``probe`` (``path`` or a folder of it that does not exist) when it is a
    symbolic link that leads nowhere: writing through it fails, or goes elsewhere."""
    if probe.is_symlink():
        what = f"{flag} {path}" if probe == path else f"{flag} {path}: {probe}"
        raise ConfigError(f"{what} is a symbolic link that leads nowhere (a loop, or its target "
                          "is missing): remove the link or choose another path")


def check_output_file(path: Path, flag: str = "--out") -> None:
    """Refuse an output file path that is a directory or whose folder cannot be written."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{flag} {path} is a directory, not a file")
    if path.exists() and not os.access(path, os.W_OK):
        raise ConfigError(f"{flag} {path} is not writable")
    check_output_dir(path.parent, flag=f"{flag} {path}: its folder")


__all__ = ["DESC_2016", "DESC_2016_HEADER", "EFF_2016", "HAND_DESC", "HAND_EFF", "PUBLISHED_FILES",
           "RunDir", "TOOL_DESC", "TOOL_EFF", "ToolsDir", "ViewsDir", "as_run", "check_output_dir", "check_output_file"]
