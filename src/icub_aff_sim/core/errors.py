"""The project's exceptions: one root, a subclass per kind of bad input.

The CLI turns any IcubAffSimError into one readable line and a non-zero exit.
"""


class IcubAffSimError(Exception):
    """Root of every error this package raises on purpose."""


class ConfigError(IcubAffSimError):
    """A config file or command-line value is malformed or names an unknown thing."""


class AssetError(IcubAffSimError):
    """A model file, mesh or the icub-models installation is missing or broken."""


class UnknownNameError(ConfigError):
    """A manipulator, object, action or shape name that the vocabulary does not know."""


class FeatureError(IcubAffSimError):
    """A silhouette has no descriptors (empty, too small, clipped, unreadable)."""


class RenderError(IcubAffSimError):
    """Offscreen rendering failed (no EGL, bad size, ...)."""


class DisplayError(RenderError):
    """The interactive viewer needs a display, and there is none."""


class SimulationError(IcubAffSimError):
    """The physics became unstable (NaN, object off the table, ...)."""


class UnsafeActionError(IcubAffSimError):
    """An action target lies outside the robot's safety limits."""


class DatasetError(IcubAffSimError):
    """A data file is malformed, of the wrong version, or belongs to another run."""


class WriteError(DatasetError):
    """A file or folder could not be written: a full disk, a read-only file system, no
    permission, a folder where a file belongs, a symbolic link loop.

    ``path`` is what was being written, ``errno`` the system's error number (None when
    the library that wrote gave none), ``reason`` and ``hint`` the message's two halves.
    """

    def __init__(self, path, reason: str, hint: str, errno: int | None = None):
        super().__init__(f"cannot write {path}: {reason}; {hint}")
        self.path, self.reason, self.hint, self.errno = path, reason, hint, errno

    @property
    def disk_full(self) -> bool:
        import errno

        return self.errno in (errno.ENOSPC, errno.EDQUOT)


class ModelError(IcubAffSimError):
    """A saved network is tampered with, of the wrong version, or not trained."""


class ToolGeometryError(ConfigError):
    """A generated tool cannot be used: its head hits the hand, or it meets the table."""


class Interrupted(IcubAffSimError):
    """The user stopped a command (Ctrl-C, SIGTERM) after it saved what it had.

    ``exit_status`` is 128 + the signal number (130 for Ctrl-C, 143 for SIGTERM).
    """

    def __init__(self, message: str, exit_status: int):
        super().__init__(message)
        self.exit_status = exit_status
