import os

os.environ.setdefault("MUJOCO_GL", "egl")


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
