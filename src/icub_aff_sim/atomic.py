"""Atomic writes: every file a run holds is written to a temporary name in its folder and
renamed over the target, so a killed process leaves the old file or the new one, never
half of one (and a rerun picks up where it stopped)."""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_MODE = 0o666 & ~_umask()  # what open() would give: mkstemp's files are 0600


def atomic_write(path: Path, write: Callable[[str], object]) -> None:
    """Make ``path`` (and its folder) by ``write(temporary path)`` and a rename."""
    path = Path(path)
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


__all__ = ["atomic_write", "atomic_write_bytes", "atomic_write_json"]
