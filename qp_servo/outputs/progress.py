"""A minimal progress bar on stderr for long work (no dependency).

On a terminal it redraws one line; otherwise (logs, CI) it prints a line at each
tenth of the work, so output stays short.
"""

from __future__ import annotations

import sys
import time


class Progress:
    """Progress over ``total`` units of work, labelled ``unit``."""

    def __init__(self, total: int, unit: str, enabled: bool = True, stream=None) -> None:
        self.total = max(1, int(total))
        self.unit = unit
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.done = 0
        self.start = time.perf_counter()
        self._tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self._last_tenth = -1

    def __call__(self, done: int, total: int | None = None) -> None:
        """Set the amount done (usable as a ``progress(step, total)`` callback)."""
        if total is not None:
            self.total = max(1, int(total))
        self.done = done
        self._draw("")

    def advance(self, note: str = "") -> None:
        self.done += 1
        self._draw(note)

    def _draw(self, note: str) -> None:
        if not self.enabled:
            return
        frac = min(1.0, self.done / self.total)
        elapsed = time.perf_counter() - self.start
        filled = int(frac * 30)
        line = (
            f"[{'#' * filled}{'.' * (30 - filled)}] {self.done}/{self.total} {self.unit} "
            f"{elapsed:5.1f} s {note}"
        )
        if self._tty:
            self.stream.write("\r" + line.ljust(90))
            self.stream.flush()
        else:
            tenth = int(frac * 10)
            if tenth != self._last_tenth or note:
                self._last_tenth = tenth
                self.stream.write(line + "\n")
                self.stream.flush()

    def close(self) -> None:
        if self.enabled and self._tty:
            self.stream.write("\n")
            self.stream.flush()
