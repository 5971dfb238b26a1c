"""Progress of a long stage, readable on a terminal and in a log.

On a terminal: a tqdm bar (done/total, rate, ETA, counts). When stderr is not a terminal
(a batch job, ``nohup``, CI, ``2> log``): one plain line every 10 % of the work or every
30 s, whichever comes first, and one at the end, e.g.
``collect: 240/480 (50%), 3.1 trial/s, ETA 1 min 17 s; ok 238, unstable 2``, instead of
carriage-return updates that pile up into one endless log line.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping

#: A plain line every this fraction of the total, or every this many seconds.
LINE_EVERY_FRACTION = 0.10
LINE_EVERY_SECONDS = 30.0


def _duration(seconds: float) -> str:
    seconds = max(0, round(seconds))
    if seconds < 60:
        return f"{seconds} s"
    minutes, s = divmod(seconds, 60)
    if minutes < 60:
        return f"{minutes} min {s} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes} min"


class Progress:
    """``update(n, counts)`` after each piece of work; ``close()`` at the end (or use ``with``)."""

    def __init__(self, total: int, desc: str, unit: str = "it", initial: int = 0,
                 enabled: bool = True, stream=None, terminal: bool | None = None):
        self.total, self.desc, self.unit = total, desc, unit
        self.initial = self.done = initial
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.counts: dict[str, int] = {}
        self._start = self._last_line = time.monotonic()
        self._next_fraction = LINE_EVERY_FRACTION
        while self.total and self._next_fraction <= initial / self.total:
            self._next_fraction += LINE_EVERY_FRACTION
        self._printed_at = None
        self._bar = None
        if terminal is None:
            terminal = bool(getattr(self.stream, "isatty", lambda: False)())
        if enabled and terminal:
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=initial, unit=unit, desc=desc, smoothing=0.05,
                             file=self.stream)

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def update(self, n: int = 1, counts: Mapping[str, int] | None = None) -> None:
        self.done += n
        if counts is not None:
            self.counts = {str(k): int(v) for k, v in counts.items()}
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.update(n)
            if self.counts:
                self._bar.set_postfix(self.counts, refresh=False)
            return
        now = time.monotonic()
        fraction = self.done / self.total if self.total else 1.0
        if fraction + 1e-12 >= self._next_fraction or now - self._last_line >= LINE_EVERY_SECONDS:
            while self._next_fraction <= fraction + 1e-12:
                self._next_fraction += LINE_EVERY_FRACTION
            self._line(now)

    def line(self, now: float | None = None) -> str:
        """The plain progress line as it stands."""
        now = time.monotonic() if now is None else now
        elapsed = now - self._start
        ran = self.done - self.initial
        rate = ran / elapsed if elapsed > 0 else 0.0
        pct = 100.0 * self.done / self.total if self.total else 100.0
        text = f"{self.desc}: {self.done}/{self.total} ({pct:.0f}%), {rate:.2f} {self.unit}/s"
        if self.done < self.total:
            text += f", ETA {_duration((self.total - self.done) / rate)}" if rate > 0 else ", ETA ?"
        else:
            text += f", {_duration(elapsed)}"
        if self.counts:
            text += "; " + ", ".join(f"{k} {v}" for k, v in sorted(self.counts.items()))
        return text

    def _line(self, now: float) -> None:
        print(self.line(now), file=self.stream, flush=True)
        self._last_line = now
        self._printed_at = self.done

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        elif self.enabled and self._printed_at != self.done:
            self._line(time.monotonic())
        self.enabled = False
