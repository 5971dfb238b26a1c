"""Stop requests: Ctrl-C, SIGTERM and SIGHUP end a command after it saved what it had.

Within ``handling()`` a stop signal is recorded, then raised in the main thread as
KeyboardInterrupt (SIGINT) or Stop (SIGTERM, SIGHUP: the terminal closed), so that a
long computation ends at once and the code unwinding it saves what is finished. The
signal is taken from the record, never from the exception: libraries re-raise what
they catch with a new message (dm_control's XML parser turns Stop(15) into
Stop("Line 3: error while parsing element <geom>: 15")) or as another type, and any
exception while a stop is recorded is that stop (``signal_of``) unless it is one of the
package's own errors.

Within ``shielded()`` a stop is only recorded, and raised when the block ends: a file
being written and its bookkeeping (a part file and the buffer it came from) finish
together, so a stop never leaves a row written twice or not at all. A signal that was
ignored when the command started (``nohup`` ignores SIGHUP) stays ignored. An import is
never cut: the stop is raised when it is done.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable
from types import TracebackType

from ..core.errors import IcubAffSimError, Interrupted

#: The signals that stop a command: Ctrl-C, ``kill`` and a closed terminal.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class Stop(BaseException):
    """SIGTERM or SIGHUP, raised in the main thread (a BaseException, like
    KeyboardInterrupt, so that ``except Exception`` does not swallow it). Which signal
    it was is ``requested()``: the arguments may have been rewritten on the way."""


_requested: int | None = None  # the first stop signal since handling() began
_pending = False  # a signal that came while shielded, raised when the shield ends
_shield = 0
_depth = 0


def requested() -> int | None:
    """The first stop signal received within handling(), or None."""
    return _requested


def signal_of(exc: BaseException) -> int | None:
    """The stop signal behind ``exc``, or None when it is an exception of its own.

    A stop recorded within handling() is behind any exception but the package's own
    errors (those say something a stop must not hide, a full disk say): a library may
    have wrapped the Stop in another type. A KeyboardInterrupt raised without our
    handler is SIGINT.
    """
    stopping = _requested if _depth > 0 else None
    if isinstance(exc, KeyboardInterrupt):
        return int(signal.SIGINT) if stopping is None else stopping
    if isinstance(exc, Stop):
        return int(signal.SIGTERM) if stopping is None else stopping
    if isinstance(exc, IcubAffSimError):
        return None
    return stopping


def name(signum: int) -> str:
    """SIGTERM, SIGHUP, ..."""
    return signal.Signals(signum).name


def check() -> None:
    """Raise the recorded stop: at a safe point, in case the exception it raised was
    swallowed on its way (a library's ``except BaseException: pass``)."""
    global _pending
    if _requested is not None and _shield == 0:
        _pending = False
        _raise(_requested)


def _raise(signum: int) -> None:
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise Stop(signum)


#: Seconds between the looks at whether an import that a stop waits for has ended.
IMPORT_WAIT = 0.05


def _importing(frame) -> bool:
    """Whether ``frame`` runs within an import: a module cut there stays half
    initialised for good (a C extension's types registered, its module gone), and the
    saving that follows would fail to import it."""
    while frame is not None:
        if frame.f_code.co_filename.startswith("<frozen importlib"):
            return True
        frame = frame.f_back
    return False


def _again(signum: int) -> None:
    """The signal sent to the main thread once more (a real one: it ends a sleep or a
    wait), unless our handler is gone (handling() ended)."""
    if signal.getsignal(signum) is _handler:
        signal.pthread_kill(threading.main_thread().ident, signum)


def _handler(signum: int, frame) -> None:
    global _requested, _pending
    if _requested is None:
        _requested = signum
    if _shield:
        _pending = True
    elif _importing(frame):  # raised once the import is done
        timer = threading.Timer(IMPORT_WAIT, _again, (signum,))
        timer.daemon = True
        timer.start()
    else:
        _raise(signum)


def block() -> None:
    """Hold the stop signals until handling() (kept across exec: a signal that comes
    while the command executes itself again is delivered, not lost to the default
    action that ends the process without a word)."""
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)


class handling:
    """Within the block (main thread only, nested blocks are one), the stop signals
    raise as described above; a signal held by block() is recorded on entry and
    raised by the first check(). ``ignore_after``: the signals are ignored after the
    block rather than given back their handlers (a program whose exit status is
    decided: a stop while the interpreter shuts down would end it without its line)."""

    def __init__(self, ignore_after: bool = False):
        self.ignore_after = ignore_after

    def __enter__(self) -> handling:
        global _requested, _pending, _depth
        self.old: dict[int, object] = {}
        if threading.current_thread() is not threading.main_thread():
            return self
        _depth += 1
        if _depth > 1:
            return self
        _requested, _pending = None, False
        for s in STOP_SIGNALS:
            old = signal.getsignal(s)
            if old is signal.SIG_IGN or old is None:  # nohup, or a handler not set from Python
                continue
            if s == signal.SIGINT and old is not signal.default_int_handler:
                continue  # an embedding program's own Ctrl-C handling
            self.old[s] = signal.signal(s, _handler)
        with shielded(raise_pending=False):
            if hasattr(signal, "pthread_sigmask"):
                signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
        return self

    def __exit__(self, *exc) -> bool:
        global _depth
        if threading.current_thread() is not threading.main_thread():
            return False
        _depth -= 1
        for s, h in self.old.items():
            signal.signal(s, signal.SIG_IGN if self.ignore_after else h)
        return False


def spawn_pool(processes: int, initializer: Callable, initargs: tuple):
    """A multiprocessing pool of *spawn* processes, started whole: a stop meanwhile is
    raised once it is (a process cut while handed its start-up data prints a traceback
    of its own), and multiprocessing's resource tracker is started holding SIGHUP."""
    import multiprocessing as mp

    with shielded(raise_pending=False):
        _start_resource_tracker()
        pool = mp.get_context("spawn").Pool(processes, initializer=initializer,
                                            initargs=initargs)
    return pool


def _start_resource_tracker() -> None:
    """Start multiprocessing's resource tracker with SIGHUP held for good: it ignores
    Ctrl-C and SIGTERM itself, and a SIGHUP to the process group (a terminal closed)
    would end it, and the tracker started again would print a traceback per semaphore
    of the pool. A SIGHUP meanwhile reaches this process when it is released."""
    from multiprocessing import resource_tracker

    if not hasattr(signal, "pthread_sigmask"):
        resource_tracker.ensure_running()
        return
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGHUP})
    try:
        resource_tracker.ensure_running()
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGHUP})


class said:
    """Within the block (itself a handling() block) a stop becomes ``say(signal)``, the
    Interrupted whose line says what is saved and how to resume; with ``again``, an
    Interrupted from within (a stage's) is said again by ``say``."""

    def __init__(self, say: Callable[[int], Interrupted], again: bool = False):
        self.say, self.again = say, again
        self.handling = handling()

    def __enter__(self) -> said:
        self.handling.__enter__()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> bool:
        try:
            if exc is None:
                return False
            if self.again and isinstance(exc, Interrupted):
                signum: int | None = exc.exit_status - 128
            else:
                signum = signal_of(exc)
            if signum is None:  # an error of its own (an Interrupted already said, too)
                return False
            with shielded(raise_pending=False):  # a second signal: we are stopping anyway
                raise self.say(signum) from None
        finally:
            self.handling.__exit__(exc_type, exc, tb)


class shielded:
    """Within the block a stop signal is recorded, not raised; it is raised when the
    outermost shield ends (unless ``raise_pending`` is false or an exception is already
    on its way)."""

    def __init__(self, raise_pending: bool = True):
        self.raise_pending = raise_pending

    def __enter__(self) -> shielded:
        global _shield
        self.main = threading.current_thread() is threading.main_thread()
        if self.main:  # signal handlers run in the main thread only
            _shield += 1
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> bool:
        global _shield, _pending
        if not self.main:
            return False
        _shield -= 1
        if _shield == 0 and _pending and self.raise_pending and exc_type is None:
            _pending = False
            _raise(_requested)
        return False


__all__ = ["STOP_SIGNALS", "Stop", "block", "check", "handling", "name", "requested", "said",
           "shielded", "signal_of", "spawn_pool"]
