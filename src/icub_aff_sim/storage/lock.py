"""The writer's lock of a run directory (``.lock``): one writer at a time.

Whoever writes a run (collect, reproduce, import-published, evaluate) holds an
exclusive ``flock`` on it and writes its pid and host into it. A second writer is
refused at once, naming the holder. The kernel drops the lock of a process that dies
(even ``kill -9``), so a stale lock never blocks: the next writer takes it over. The
lock is re-entrant within one process (reproduce holds it while its campaign stage
takes it too).
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import socket
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ..core.errors import DatasetError
from ..core.io import make_dirs


class RunLockedError(DatasetError):
    """Another process holds the run directory's writer's lock."""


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


__all__ = ["RunLockedError", "check_lock", "writer_lock"]
