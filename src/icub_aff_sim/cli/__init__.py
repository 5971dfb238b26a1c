"""The ``icub-aff-sim`` command: main, its exit statuses, stops and checks of the process.

One subcommand per stage, each group of them in its own module (parser.py assembles
them). Every IcubAffSimError becomes one line on stderr and exit status 2; a run whose
work partly failed (some views could not be rendered) exits 3 after writing the rest.
"""

from __future__ import annotations

import argparse
import os
import sys

from ..core.errors import ConfigError, IcubAffSimError, Interrupted
from .options import EXIT_ERROR, refuse_blank_path
from .parser import build_parser

#: Commands that simulate trials or render views: told when this process's numerics are
#: not the pinned ones (beyond x86-64, or ICUB_AFF_SIM_NUMERICS=native).
SIMULATING = ("collect", "reproduce", "replay", "imagine", "regress")


def _note_numerics(command: str) -> None:
    """One line on stderr when trials here may differ from other machines' in the last
    bits; the workers of this run inherit the flag that keeps them quiet."""
    from ..core.numerics import take_note

    note = take_note()
    if note:
        print(f"icub-aff-sim {command}: {note}", file=sys.stderr)


#: MUJOCO_GL values both MuJoCo and dm_control accept (synonyms of egl, glfw, osmesa and
#: of no rendering); either library raises at import on any other.
MUJOCO_GL_VALUES = ("egl", "glfw", "osmesa", "", "on", "enable", "enabled", "true", "1",
                    "off", "disable", "disabled", "false", "0")


def _check_mujoco_gl() -> None:
    value = os.environ.get("MUJOCO_GL")
    if value is not None and value not in MUJOCO_GL_VALUES:
        raise ConfigError(f"MUJOCO_GL={value!r} is not a rendering backend: set it to egl "
                          "(headless, the default), glfw (a display) or osmesa (software "
                          "rendering), or unset it")


def main(argv: list[str] | None = None) -> int:
    """The command line; run as a program (``argv`` None) it first makes sure its process
    computes with the pinned numeric kernels (numerics.reexec_pinned), so its trials are
    the same on every x86-64 CPU. Ctrl-C, SIGTERM and SIGHUP end every command with one
    line and exit status 128 + the signal (signals.py), once it saved what it had."""
    from ..pipeline import signals

    if argv is None:
        signals.block()  # until handled below: a stop while executing again is not lost
        from ..core.numerics import reexec_pinned

        reexec_pinned()
    parser = build_parser()
    args = parser.parse_args(argv)
    with signals.handling(ignore_after=argv is None):
        try:
            signals.check()  # a signal held since the start
            refuse_blank_path(args)
            _check_mujoco_gl()
            if args.command in SIMULATING:
                _note_numerics(args.command)
            status = args.func(args)
            sys.stdout.flush()  # a closed reader (`| head`) is seen here, not at exit
            return status
        except BaseException as exc:
            with signals.shielded(raise_pending=False):  # stopping: a second signal waits
                return _exit(args, exc)


def _exit(args: argparse.Namespace, exc: BaseException) -> int:
    """The exit status for ``exc``, after its one line on stderr (re-raised when it is
    neither the package's error nor a stop: a bug, whose traceback is wanted)."""
    from ..pipeline import signals

    command = args.command
    if isinstance(exc, Interrupted):  # saved what it had: say so, and how to resume
        print(f"icub-aff-sim {command}: {exc}", file=sys.stderr)
        return exc.exit_status
    signum = signals.signal_of(exc)
    if signum is not None:  # stopped outside the work that says what it saved
        print(f"icub-aff-sim {command}: {_stopped(args, signum)}", file=sys.stderr)
        return 128 + signum
    if isinstance(exc, IcubAffSimError):
        print(f"icub-aff-sim {command}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    if isinstance(exc, BrokenPipeError) and _stdout_closed():
        # The reader of stdout stopped (`regress RUN ... | head`): what it read was what it
        # wanted. Quiet, with a shell's status for a pipe closed on the writer (128 + 13);
        # stdout goes to /dev/null so the interpreter's last flush cannot fail again.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 128 + 13
    if isinstance(exc, OSError):  # a file operation the system refused where none was expected
        from ..core.io import describe_os_error

        print(f"icub-aff-sim {command}: error: {describe_os_error(exc)}", file=sys.stderr)
        return EXIT_ERROR
    raise exc


def _stdout_closed() -> bool:
    """Whether stdout is a pipe whose reader is gone (poll says POLLERR on its write end);
    a broken pipe elsewhere (a worker's socket) stays an error."""
    import select

    try:
        poller = select.poll()
        poller.register(sys.stdout.fileno(), select.POLLOUT)
        return any(event & select.POLLERR for _, event in poller.poll(0))
    except (OSError, ValueError, AttributeError):
        return False


def _stopped(args: argparse.Namespace, signum: int) -> str:
    """The line of a stop outside a campaign's own handling (the config read, the lock,
    the simulator's imports, the summary printed): for collect and reproduce the
    campaign's line (how many trials RUN holds), for the others the signal."""
    from ..pipeline import signals

    if args.command in ("collect", "reproduce"):
        try:
            from ..config import load_config
            from ..pipeline.campaign import interrupted  # imported again if the stop cut its import
            from ..storage.rundir import RunDir

            return str(interrupted(signum, load_config(args.config), RunDir(args.out)))
        except Exception:  # noqa: BLE001 (a bad config or OUT: said by the rerun)
            pass
    return (f"interrupted by {signals.name(signum)}; what it finished is saved: run the "
            "same command again to resume")


__all__ = ["main", "build_parser"]
