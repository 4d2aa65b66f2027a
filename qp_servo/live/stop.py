"""Asking the wall-clock loop to stop: from a signal handler, another thread or a test.

A :class:`StopRequest` is a flag and a self-pipe: :meth:`StopRequest.set` writes a
byte to the pipe, so a sleeping loop (``select`` on the pipe, in
:meth:`StopRequest.wait`) wakes at once. It takes no lock, so it is safe in a Python
signal handler, which runs in the main thread between two bytecodes (a handler that
set a :class:`threading.Event` could deadlock on the Event's own lock, taken by the
code it interrupted).

:func:`stop_on_signals` installs handlers of SIGINT (Ctrl-C) and SIGTERM that set the
request and remember the signal; the command line exits with :func:`exit_code`
(128 + the signal's number: 130 for SIGINT, 143 for SIGTERM). A second signal while
the arm is being stopped is ignored: stopping takes well under a second.
"""

from __future__ import annotations

import os
import select
import signal
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

#: The signals that stop the loop.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopRequest:
    """A request to stop, set once (later calls keep the first reason).

    Attributes:
        reason: Why (``"SIGINT"``, ``"SIGTERM"``, or the caller's word), or None.
        signum: The signal's number, or None when not set by a signal.
        wall_s: When it was set, on the machine's monotonic clock
            (``time.monotonic``: the client's own reaction is measured on it), or None.
    """

    def __init__(self) -> None:
        self.reason: str | None = None
        self.signum: int | None = None
        self.wall_s: float | None = None
        self._read, self._write = os.pipe()
        os.set_blocking(self._read, False)
        os.set_blocking(self._write, False)

    def set(self, reason: str = "stop requested", signum: int | None = None) -> None:
        """Ask the loop to stop (no lock: safe in a signal handler)."""
        if self.reason is None:
            self.wall_s = time.monotonic()
            self.signum = signum
            self.reason = reason
        try:
            os.write(self._write, b"x")
        except (BlockingIOError, OSError):  # Full (already woken) or closed.
            pass

    def is_set(self) -> bool:
        return self.reason is not None

    def wait(self, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` for the request; whether it is set."""
        if self.is_set():
            return True
        try:
            readable, _, _ = select.select([self._read], [], [], max(0.0, timeout_s))
        except (OSError, ValueError):  # Closed.
            return self.is_set()
        if readable:
            try:
                os.read(self._read, 64)
            except (BlockingIOError, OSError):
                pass
        return self.is_set()

    def close(self) -> None:
        """Close the pipe (idempotent)."""
        for fd in (self._read, self._write):
            try:
                os.close(fd)
            except OSError:
                pass
        self._read = self._write = -1

    def __del__(self) -> None:
        if getattr(self, "_read", -1) >= 0:
            self.close()

    def __enter__(self) -> StopRequest:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()


def exit_code(request: StopRequest) -> int | None:
    """The shell's exit code of a run stopped by a signal (128 + its number), else None."""
    return None if request.signum is None else 128 + int(request.signum)


@contextmanager
def stop_on_signals(request: StopRequest, signals=STOP_SIGNALS) -> Iterator[StopRequest]:
    """While inside, SIGINT and SIGTERM set ``request`` instead of ending the process;
    the previous handlers are restored on leaving. Only the main thread can install
    signal handlers; elsewhere this does nothing (the caller stops the loop itself)."""
    if threading.current_thread() is not threading.main_thread():
        yield request
        return

    def handler(signum, _frame) -> None:
        request.set(signal.Signals(signum).name, signum)

    previous = {s: signal.signal(s, handler) for s in signals}
    try:
        yield request
    finally:
        for s, old in previous.items():
            signal.signal(s, old)
