"""Atomic writes: every file a run holds is written to a temporary name in its folder and
renamed over the target, so a killed process leaves the old file or the new one, never
half of one (and a rerun picks up where it stopped).

A write the system refuses (a full disk, a read-only file system, no permission, a
folder in the way, a symbolic link loop) raises :class:`~.errors.WriteError`, whose one
line names the file, the reason and what to do; the temporary file is removed.
"""

from __future__ import annotations

import errno
import json
import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from .errors import WriteError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_MODE = 0o666 & ~_umask()  # what open() would give: mkstemp's files are 0600

_RERUN = "run the same command again"
#: errno -> (why the write failed, what to do), in the user's words.
_WHY: dict[int, tuple[str, str]] = {
    errno.ENOSPC: ("the disk is full", f"free some space, then {_RERUN}"),
    errno.EDQUOT: ("the disk quota is exceeded", f"free some space or raise the quota, then {_RERUN}"),
    errno.EROFS: ("the file system is read-only", "choose a writable place"),
    errno.EACCES: ("permission denied", "make it writable for this user or choose another place"),
    errno.EPERM: ("operation not permitted", "make it writable for this user or choose another place"),
    errno.EISDIR: ("a folder is in the way", "move the folder away or choose another path"),
    errno.ENOTDIR: ("a part of its path is a file, not a folder",
                    "move that file away or choose another path"),
    errno.ELOOP: ("a symbolic link loop in its path", "remove the link or choose another path"),
    errno.ENAMETOOLONG: ("its name is too long", "choose a shorter path"),
    errno.ENOENT: ("its folder cannot be made there", "choose another place"),
}
_FILE = ("a file is where a folder belongs", "move that file away or choose another path")
_LINK = ("a symbolic link in its path leads nowhere (a loop, or a missing target)",
         "remove the link or choose another path")


def _at(exc: OSError) -> Path | None:
    return Path(exc.filename) if isinstance(exc.filename, str | os.PathLike) else None


def _why(exc: OSError) -> tuple[str, str]:
    at = _at(exc)
    if exc.errno == errno.EEXIST and at is not None and at.is_symlink() and not at.exists():
        return _LINK  # mkdir(exist_ok=True) on a link that leads nowhere
    if exc.errno == errno.EEXIST and at is not None and not at.is_dir():
        return _FILE  # mkdir(exist_ok=True) on a file
    return _WHY.get(exc.errno, (exc.strerror or str(exc), "choose another place"))


def describe_os_error(exc: OSError) -> str:
    """One line for an OSError of any file operation: the path, why, what to do."""
    reason, hint = _why(exc)
    return f"{exc.filename or 'a file'}: {reason}; {hint}"


def _in_the_way(path: Path, code: int | None) -> Path | None:
    """The first folder of ``path`` that is a file (ENOTDIR) or a symbolic link that
    leads nowhere (ELOOP), if one is."""
    for folder in reversed(path.parents):
        if code == errno.ENOTDIR and folder.exists() and not folder.is_dir():
            return folder
        if code == errno.ELOOP and folder.is_symlink() and not folder.exists():
            return folder
    return None


def write_error(path: Path, exc: OSError) -> WriteError:
    """The one-line error of the OSError ``exc`` raised while writing ``path``."""
    path = Path(path)
    at = _at(exc)
    reason, hint = _why(exc)
    at = _in_the_way(path, exc.errno) or at  # the file or the link that is in the way
    temporary = at is not None and at.parent == path.parent and at.name.startswith(".")
    if at is not None and at != path and not temporary:
        reason += f" ({at})"
    return WriteError(path, reason, hint, exc.errno)


@contextmanager
def writing(path: Path) -> Iterator[None]:
    """Within the block, an OSError becomes the WriteError of ``path``."""
    try:
        yield
    except OSError as exc:
        raise write_error(path, exc) from None


def make_dirs(path: Path) -> Path:
    """``path`` and its parents as folders (mkdir -p), refusals as a WriteError."""
    path = Path(path)
    with writing(path):
        path.mkdir(parents=True, exist_ok=True)
    return path


def atomic_write(path: Path, write: Callable[[str], object]) -> None:
    """Make ``path`` (and its folder) by ``write(temporary path)`` and a rename."""
    path = Path(path)
    with writing(path):
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
        os.close(fd)
        try:
            write(tmp)
            os.chmod(tmp, _MODE)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename."""
    atomic_write(path, lambda tmp: Path(tmp).write_bytes(data))


def atomic_write_json(path: Path, obj) -> None:
    """Write ``obj`` as indented JSON (with a final newline), atomically."""
    atomic_write_bytes(path, (json.dumps(obj, indent=2) + "\n").encode())


__all__ = ["atomic_write", "atomic_write_bytes", "atomic_write_json", "describe_os_error",
           "make_dirs", "write_error", "writing"]
