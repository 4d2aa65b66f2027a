"""The clock of the wall-clock loop: the time now, and sleeping until a deadline.

The loop runs on absolute deadlines :math:`t_0 + kT` of one clock; the cameras stamp
their frames and the simulated driver advances its physics on the same clock, so every
time a law sees is on it (s, arbitrary origin: only differences mean something).

- :class:`WallClock`: ``time.monotonic``; a sleep ends early when a
  :class:`~qp_servo.live.stop.StopRequest` is set (a signal, another thread).
- :class:`RobotClock`: the robot's own clock (its state's time), for a simulated robot
  that may run slower than real time (franky-sim on a loaded machine): the whole run
  (deadlines, frame stamps, the rendered target's trajectory, the law's times) then
  slows with it, instead of leaving the arm behind a target that moves in wall-clock
  time. On a real arm the robot's clock runs with the wall clock.
- :class:`ManualClock`: for tests; time moves only when the loop sleeps or a part
  advances it, so a test runs the loop as fast as the machine allows, the same way
  every time.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol, runtime_checkable

from ..robots.driver import RobotState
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


class RobotClock:
    """The robot's clock (:attr:`~qp_servo.robots.driver.RobotState.time_s`) as the
    loop's clock.

    :meth:`now` reads the robot (franky: 0.04 ms; its clock has 1 ms steps);
    :meth:`sleep_until` sleeps on the wall clock in steps of at most ``poll_s``,
    reading the robot between them, until its clock reaches the deadline. A dead link
    raises the driver's :class:`~qp_servo.exceptions.DriverError` from either.

    Args:
        read: The driver's ``read`` (e.g. :meth:`FrankyDriver.read`).
        poll_s: The longest wall-clock sleep between two readings, s.
    """

    def __init__(self, read: Callable[[], RobotState], poll_s: float = 0.001) -> None:
        if not poll_s > 0.0:
            raise ValueError(f"poll_s must be positive, got {poll_s}")
        self.read = read
        self.poll_s = float(poll_s)

    def now(self) -> float:
        return self.read().time_s

    def sleep_until(self, deadline: float, stop: StopRequest | None = None) -> bool:
        while True:
            if stop is not None and stop.is_set():
                return False
            remaining = deadline - self.now()
            if remaining <= 0.0:
                return True
            wait = min(remaining, self.poll_s)  # Robot seconds are at least this long.
            if stop is None:
                time.sleep(wait)
            else:
                stop.wait(wait)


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
