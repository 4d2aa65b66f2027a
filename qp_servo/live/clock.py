"""The clock of the wall-clock loop: the time now, and sleeping until a deadline.

The loop runs on absolute deadlines :math:`t_0 + kT` of one clock; the cameras stamp
their frames and the simulated driver advances its physics on the same clock, so every
time a law sees is on it (s, arbitrary origin: only differences mean something).

- :class:`WallClock`: ``time.monotonic``; a sleep ends early when a
  :class:`~qp_servo.live.stop.StopRequest` is set (a signal, another thread).
- :class:`ManualClock`: for tests; time moves only when the loop sleeps or a part
  advances it, so a test runs the loop as fast as the machine allows, the same way
  every time.
"""

from __future__ import annotations

import time
from typing import Protocol, runtime_checkable

from .stop import StopRequest


@runtime_checkable
class Clock(Protocol):
    """Time in seconds on one monotonic clock."""

    def now(self) -> float:
        """The time now, s."""
        ...

    def sleep_until(self, deadline: float, stop: StopRequest | None = None) -> bool:
        """Sleep until ``deadline`` (s, on this clock), or until ``stop`` is set.

        Returns:
            False if ``stop`` was set (before or during the sleep), else True.
        """
        ...


class WallClock:
    """The machine's monotonic clock (``time.monotonic``)."""

    def now(self) -> float:
        return time.monotonic()

    def sleep_until(self, deadline: float, stop: StopRequest | None = None) -> bool:
        while True:
            if stop is not None and stop.is_set():
                return False
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                return True
            if stop is None:
                time.sleep(remaining)
            else:
                stop.wait(remaining)


class ManualClock:
    """A clock that moves only when slept on or advanced (tests).

    Args:
        start: The time it starts at, s.
    """

    def __init__(self, start: float = 0.0) -> None:
        self.time = float(start)

    def now(self) -> float:
        return self.time

    def advance(self, seconds: float) -> None:
        """Move the time forward by ``seconds`` (>= 0): work that takes time."""
        if not seconds >= 0.0:
            raise ValueError(f"a clock advances by >= 0 s, got {seconds}")
        self.time += float(seconds)

    def sleep_until(self, deadline: float, stop: StopRequest | None = None) -> bool:
        if stop is not None and stop.is_set():
            return False
        self.time = max(self.time, float(deadline))
        return True
