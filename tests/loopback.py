"""Run a command inside a network namespace that has only loopback (for tests that start Ray).

Outside such a namespace Ray takes the machine's interface address even when told
127.0.0.1 (NOTES-API.md); inside ``unshare -n`` with ``lo`` up, its traffic stays on
127.0.0.1. Making the namespace needs root (or user namespaces): tests skip otherwise.
"""

from __future__ import annotations

import functools
import os
import shutil
import subprocess
import sys
from pathlib import Path

SRC = str(Path(__file__).parents[1] / "src")
_SETUP = 'ip link set lo up && exec "$@"'


@functools.cache
def unavailable() -> str | None:
    """Why a loopback-only namespace cannot be made here, or None when it can."""
    if not shutil.which("unshare") or not shutil.which("ip"):
        return "no unshare or ip command to make a loopback-only network namespace"
    probe = subprocess.run(["unshare", "-n", "bash", "-c", _SETUP, "bash", "true"],
                           capture_output=True, text=True)
    if probe.returncode != 0:
        return ("cannot make a loopback-only network namespace (unshare -n needs root): "
                + (probe.stderr.strip().splitlines() or ["?"])[-1])
    return None


def run_python(args: list[str], timeout: float, env: dict | None = None) -> subprocess.CompletedProcess:
    """``python ARGS`` inside a fresh loopback-only network namespace, with this tree's sources."""
    env = dict(os.environ if env is None else env)
    env["PYTHONPATH"] = SRC + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("RAY_ADDRESS", None)
    cmd = ["unshare", "-n", "bash", "-c", _SETUP, "bash", sys.executable, *args]
    return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout)
