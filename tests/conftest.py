import os
import sys
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

# The suite tests the tree it is in, also where another checkout of the package is
# installed (an editable install points at one tree): this tree's sources come first,
# here and in every process a test starts.
SRC = str(Path(__file__).resolve().parents[1] / "src")
if sys.path[:1] != [SRC]:
    sys.path.insert(0, SRC)
if os.environ.get("PYTHONPATH", "").split(os.pathsep)[0] != SRC:
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (SRC, os.environ.get("PYTHONPATH")) if p)


def pytest_configure(config):
    """Run the suite with the pinned numeric kernels, as the command line does: tests that
    compare trials with stored rows hold bit for bit on every x86-64 CPU only then. The
    settings take effect when a process starts, so pytest is started again with them
    (once; output capture is released first so the new process writes to the terminal)."""
    from icub_aff_sim.core.numerics import MARKER, is_x86_64, reexec_pinned

    if not is_x86_64() or os.environ.get(MARKER):
        return
    capture = config.pluginmanager.getplugin("capturemanager")
    if capture is not None:
        capture.suspend_global_capture(in_=True)
    reexec_pinned()


@pytest.fixture(scope="module")
def imported(tmp_path_factory):
    """A synthetic dataset in the published format (tests/synthetic.py) imported into a
    run: (its folder, the run, the ImportSummary)."""
    from icub_aff_sim.storage.published import import_published
    from synthetic import write_synthetic_published

    root = tmp_path_factory.mktemp("published")
    src = write_synthetic_published(root / "src", reps=2)
    summary = import_published(src, root / "run")
    return src, root / "run", summary
