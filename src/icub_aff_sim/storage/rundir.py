"""The run directory: its layout, its manifest and the writer's lock.

A run directory is what users keep, share and train on months later, so one class
owns it:

- **Layout**: every path inside a run is a property of :class:`RunDir` (``trials_dir``,
  ``views_table``, ``model(name)``, ...); no other module joins names onto a run's root.
- **Manifest** (``manifest.json``): one schema for every kind of run (a simulated
  campaign or an import of the published dataset) with a ``format_version`` checked on
  every open: a newer or unknown version, or a file that is not a JSON object, is
  refused in one line. Version 1 manifests (two schemas, before this module) are read
  and rewritten as version 2 by the next writer.
- **Lock** (``.lock``): whoever writes a run (collect, reproduce, import-published,
  evaluate) holds an exclusive ``flock`` on it and writes its pid and host into it. A
  second writer is refused at once, naming the holder. The kernel drops the lock of a
  process that dies (even ``kill -9``), so a stale lock never blocks: the next writer
  takes it over. The lock is re-entrant within one process (reproduce holds it while
  its campaign stage takes it too).
- **Trials table**: read once per command (:meth:`RunDir.trials`), and kept current by
  :meth:`RunDir.write_trials_part`, so later stages of the same command reuse it.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import socket
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path

import pyarrow as pa

from .. import __version__
from ..core.errors import ConfigError, DatasetError
from ..core.io import atomic_write_bytes, atomic_write_json, make_dirs
from .schema import AFFORDANCES_FILE, read_trial_parts, write_trials_part

#: Version of the manifest schema (and of the run layout it describes).
FORMAT_VERSION = 2
#: Versions this code reads: 1 is upgraded on the next write.
READABLE_VERSIONS = (1, 2)
KINDS = ("campaign", "published")
TRIAL_UNITS = "positions and effects in the iCub root frame [m]"


class RunLockedError(DatasetError):
    """Another process holds the run directory's writer's lock."""


@dataclass(frozen=True)
class Manifest:
    """What a run holds and what made it (``manifest.json``).

    ``config_hash`` identifies the experiment: a campaign's config digest, or a digest
    of the imported files; a run is never mixed with another experiment.
    """

    kind: str  # "campaign" or "published"
    experiment: str
    config_hash: str
    trials: int  # trials the run is meant to hold
    config: dict | None = None  # the resolved experiment config (campaigns)
    source: dict | None = None  # where imported data came from: dir, file digests, counts
    #: what simulated the trials (campaigns: trial.simulator_fingerprint(), the physics'
    #: code, assets and library versions); None for imports and older runs
    simulator: str | None = None
    package: str = "icub-aff-sim"
    package_version: str = __version__
    format_version: int = FORMAT_VERSION
    trial_columns_units: str = TRIAL_UNITS

    def as_json(self) -> dict:
        return {"format_version": self.format_version, **asdict(self)}  # the version first

    @classmethod
    def from_json(cls, raw, where: Path) -> Manifest:
        """Validate a parsed manifest; version 1 (either old schema) is upgraded."""
        if not isinstance(raw, dict):
            raise DatasetError(f"{where} is not a run manifest (a JSON object); got a JSON "
                               f"{type(raw).__name__}: move it away or choose another --out")
        version = raw.get("format_version")
        if isinstance(version, bool) or not isinstance(version, int) or version not in READABLE_VERSIONS:
            newer = isinstance(version, int) and not isinstance(version, bool) and version > FORMAT_VERSION
            why = ("a newer icub-aff-sim wrote it: upgrade the package" if newer
                   else "an unknown version")
            raise DatasetError(f"{where} has manifest format version {version!r}; this "
                               f"icub-aff-sim {__version__} reads {', '.join(map(str, READABLE_VERSIONS))} "
                               f"({why})")
        if version == 1:
            raw = _upgrade_v1(raw)
        known = {f for f in cls.__dataclass_fields__}
        try:
            kwargs = {k: v for k, v in raw.items() if k in known}
            manifest = cls(**kwargs)
        except TypeError as exc:
            raise DatasetError(f"{where} is not a run manifest: {exc}") from None
        if manifest.kind not in KINDS or not isinstance(manifest.config_hash, str):
            raise DatasetError(f"{where} is not a run manifest: kind {manifest.kind!r}, config_hash "
                               f"{manifest.config_hash!r}")
        return manifest


def _upgrade_v1(raw: dict) -> dict:
    """The two version-1 schemas (campaign.py's and published.py's) as version 2."""
    if raw.get("source") == "published":
        trials = raw.get("trials") or {}
        return {
            "kind": "published", "experiment": "published",
            "config_hash": raw.get("config_hash"),
            "trials": int(sum(trials.values())) if isinstance(trials, dict) else 0,
            "source": {"dir": raw.get("source_dir"), "files": raw.get("files"),
                       "trials": trials, "views": raw.get("views")},
            "package_version": raw.get("package_version", "?"),
        }
    return {
        "kind": "campaign", "experiment": raw.get("experiment"),
        "config_hash": raw.get("config_hash"), "trials": raw.get("trials", 0),
        "config": raw.get("config"), "package_version": raw.get("package_version", "?"),
    }


# --- the writer's lock -------------------------------------------------------------------

#: Locks this process holds: resolved lock path -> [file object, depth, folder fd, (dev, ino)].
_HELD: dict[str, list] = {}
#: errno values of a file system that cannot flock a folder (some network file systems).
_NO_FOLDER_LOCK = (errno.EBADF, errno.EINVAL, errno.ENOLCK, errno.EOPNOTSUPP)


def _read_nofollow(path: Path) -> str:
    """The text of ``path`` if it is a regular file (never through a symbolic link)."""
    import stat

    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC | os.O_NONBLOCK)
    except OSError:
        return ""
    with os.fdopen(fd, "rb") as f:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            return ""
        return f.read(4096).decode(errors="replace")


def _holder(path: Path) -> str:
    try:
        info = json.loads(_read_nofollow(path) or "{}")
    except ValueError:
        info = {}
    if not isinstance(info, dict) or "pid" not in info:
        return "another process (it left no pid)"
    what = f" ({info['command']})" if info.get("command") else ""
    return f"pid {info['pid']} on {info.get('host', '?')}{what}"


def _locked(path: Path) -> RunLockedError:
    return RunLockedError(f"{path.parent} is being written by {_holder(path)}; wait for it to "
                          f"finish or stop it (its lock: {path})")


def _open_lock_file(lock_path: Path) -> int:
    """The lock file's descriptor, opened for writing only if it is a regular file of its
    own inside the run: never through a symbolic link (which could point anywhere), a
    hard link (another name of a file elsewhere) or onto a folder."""
    import stat

    try:
        fd = os.open(lock_path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC
                     | os.O_NONBLOCK, 0o666)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise DatasetError(f"{lock_path} is a symbolic link: a run's lock is never followed "
                               "out of the run; remove it (nothing holds it) and run again") from None
        if exc.errno == errno.EISDIR:
            raise DatasetError(f"{lock_path} is a folder, not a lock file: move it away and run "
                               "again") from None
        raise DatasetError(f"cannot open {lock_path}: {exc.strerror}") from None
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode) or st.st_nlink != 1:
        os.close(fd)
        what = "a hard link to another file" if stat.S_ISREG(st.st_mode) else "not a regular file"
        raise DatasetError(f"{lock_path} is {what}: a run's lock is never written through it; "
                           "remove it and run again")
    os.set_blocking(fd, True)
    return fd


@contextmanager
def writer_lock(lock_path: Path, command: str = "") -> Iterator[str | None]:
    """Hold the exclusive lock at ``lock_path`` for the duration of the block.

    Two locks: on the run's folder, which a second writer cannot remove while this one
    holds it (deleting ``.lock`` defeats no one), and on the lock file, which says who
    holds it; :func:`check_lock` tells a writer whose lock file was removed or replaced.
    Yields None, or the description of a stale holder it took over. Raises
    RunLockedError at once if a live process holds it.
    """
    key = str(lock_path.parent.resolve() / lock_path.name)
    if key in _HELD:
        _HELD[key][1] += 1
        try:
            yield None
        finally:
            _HELD[key][1] -= 1
        return
    make_dirs(lock_path.parent)
    try:
        folder_fd: int | None = os.open(lock_path.parent, os.O_RDONLY | os.O_DIRECTORY
                                        | os.O_CLOEXEC)
    except OSError as exc:
        raise DatasetError(f"cannot open {lock_path.parent}: {exc.strerror}") from None
    try:
        fcntl.flock(folder_fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as exc:
        os.close(folder_fd)
        if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
            raise _locked(lock_path) from None
        if exc.errno not in _NO_FOLDER_LOCK:
            raise DatasetError(f"cannot lock {lock_path.parent}: {exc.strerror}") from None
        folder_fd = None  # the lock file alone, re-checked at each flush
    try:
        fd = _open_lock_file(lock_path)
    except BaseException:
        if folder_fd is not None:
            os.close(folder_fd)
        raise
    f = os.fdopen(fd, "r+")
    try:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as exc:
        f.close()
        if folder_fd is not None:
            os.close(folder_fd)
        if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
            raise _locked(lock_path) from None
        raise DatasetError(f"cannot lock {lock_path}: {exc.strerror}") from None
    f.seek(0)
    previous = f.read().strip()
    stale = _holder(lock_path) if previous else None  # a holder that died without releasing
    f.seek(0)
    f.truncate()
    f.write(json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "command": command}))
    f.flush()
    st = os.fstat(f.fileno())
    _HELD[key] = [f, 1, folder_fd, (st.st_dev, st.st_ino)]
    try:
        yield stale
    finally:
        del _HELD[key]
        f.seek(0)
        f.truncate()  # an empty lock file: released cleanly (never unlinked: no races)
        f.flush()
        fcntl.flock(f.fileno(), fcntl.LOCK_UN)
        f.close()
        if folder_fd is not None:
            os.close(folder_fd)


def check_lock(lock_path: Path) -> None:
    """Raise DatasetError if the lock this process holds at ``lock_path`` was removed or
    replaced (another writer could then take a new one) on a file system where the run's
    folder cannot be locked; a no-op when it holds none, or holds the folder's lock."""
    key = str(lock_path.parent.resolve() / lock_path.name)
    held = _HELD.get(key)
    if held is None or held[2] is not None:  # the folder's lock still keeps others out
        return
    try:
        st = os.stat(lock_path, follow_symlinks=False)
        same = (st.st_dev, st.st_ino) == held[3]
    except OSError:
        same = False
    if not same:
        raise DatasetError(f"{lock_path} was removed or replaced while this process held it: "
                           "another writer may be using the run; stopped here (what was "
                           "written before is saved: check who writes the run, then rerun)")


# --- the run directory ---------------------------------------------------------------------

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
    affordances = _At(AFFORDANCES_FILE)
    models_dir = _At("models")
    report_dir = _At("report")
    report = _At("report", "report.md")
    metrics = _At("report", "metrics.json")
    effects_figure = _At("report", "effects.png")
    clips_dir = _At("report", "clips")
    clips_index = _At("report", "clips", "clips.json")
    published_dir = _At("published")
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
        from .published import PUBLISHED_FILES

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
        """Hold the writer's lock (see writer_lock); the root must be creatable."""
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
        """Stop if this process's lock on the run was removed or replaced (see check_lock)."""
        check_lock(self.lock_path)

    # trials
    def trials(self) -> pa.Table:
        """The trials table, read once and kept current by write_trials_part."""
        if self._trials is None:
            self._trials = read_trial_parts(self.trial_parts())
        return self._trials

    def write_trials_part(self, table: pa.Table, stamp: str) -> Path:
        path = write_trials_part(table, self.trials_part(stamp))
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


__all__ = ["FORMAT_VERSION", "Manifest", "RunDir", "RunLockedError", "ToolsDir", "ViewsDir", "as_run",
           "check_output_dir",
           "check_lock", "check_output_file", "writer_lock"]
