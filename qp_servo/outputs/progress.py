"""A minimal progress bar on stderr for long work (no dependency).

On a terminal it redraws one line at every update; otherwise (a file, a pipe, CI logs)
it prints a line at the start, at most one every :data:`LINE_INTERVAL_S` seconds, and
one when the work is done, so a log stays short whatever the number of updates.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

#: Least time between two lines off a terminal, s.
LINE_INTERVAL_S = 5.0


class Progress:
    """Progress over ``total`` units of work, labelled ``unit``.

    Args:
        total: Units of work.
        unit: Their name (``steps``, ``cells``).
        enabled: False: print nothing.
        stream: Where to write (default: stderr).
        interval_s: Least time between two lines off a terminal.
        clock: Seconds (``time.monotonic``; a test may pass its own).
    """

    def __init__(
        self,
        total: int,
        unit: str,
        enabled: bool = True,
        stream=None,
        interval_s: float = LINE_INTERVAL_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.total = max(1, int(total))
        self.unit = unit
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.done = 0
        self.interval_s = float(interval_s)
        self._clock = clock
        self.start = clock()
        self._tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self._last_line: float | None = None
        self._finished = False

    @property
    def on_terminal(self) -> bool:
        """Whether the stream is a terminal (one redrawn line)."""
        return self._tty

    def __call__(self, done: int, total: int | None = None) -> None:
        """Set the amount done (usable as a ``progress(step, total)`` callback)."""
        if total is not None:
            self.total = max(1, int(total))
        self.done = done
        self._draw("")

    def update(self, done: int, note: str = "") -> None:
        """Set the amount done, with a note after the time (e.g. ``2/5 controllers
        done``)."""
        self.done = done
        self._draw(note)

    def advance(self, note: str = "") -> None:
        self.done += 1
        self._draw(note)

    def _draw(self, note: str) -> None:
        if not self.enabled:
            return
        now = self._clock()
        frac = min(1.0, self.done / self.total)
        filled = int(frac * 30)
        line = (
            f"[{'#' * filled}{'.' * (30 - filled)}] {self.done}/{self.total} {self.unit} "
            f"{now - self.start:5.1f} s {note}".rstrip()
        )
        if self._tty:
            self.stream.write("\r" + line.ljust(90))
            self.stream.flush()
            return
        done = self.done >= self.total
        due = self._last_line is None or now - self._last_line >= self.interval_s
        if (due or done) and not self._finished:
            self._last_line = now
            self._finished = done
            self.stream.write(line + "\n")
            self.stream.flush()

    def close(self) -> None:
        if self.enabled and self._tty:
            self.stream.write("\n")
            self.stream.flush()
