"""What the sim-to-real benchmarks share: their two arguments, a simulated run and the
imported real run, and a scratch copy of the simulated run (so a benchmark never writes
into the run it measures)."""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path


def sim_and_real(doc: str) -> argparse.Namespace:
    """The command line ``SIM REAL`` of a benchmark whose docstring is ``doc``."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("sim", type=Path, help="a simulated run (make reproduce)")
    parser.add_argument("real", type=Path, help="the imported real run (import-published)")
    return parser.parse_args()


def scratch_copy(run: Path, into: Path, *leave_out: str) -> Path:
    """``run`` copied to ``into``/sim, without the entries matching ``leave_out``."""
    copy = Path(into) / "sim"
    shutil.copytree(run, copy, ignore=shutil.ignore_patterns(*leave_out))
    return copy
