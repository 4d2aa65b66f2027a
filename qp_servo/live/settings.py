"""How the wall-clock loop runs: its rate, duration, dead-man hold, watchdog and
rest ramp (:class:`LiveSettings`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..exceptions import LiveError
from ..scenario import check_duration_rate

#: Longest dead-man hold, in periods (1 s at 50 Hz): a stalled loop must stop the arm.
MAX_HOLD_PERIODS = 50.0
#: Longest time without a usable target before the arm rests, s.
MAX_LOST_TIMEOUT_S = 10.0


@dataclass(frozen=True)
class LiveSettings:
    """How the wall-clock loop runs.

    Attributes:
        rate_hz: Control rate, Hz, in :data:`~qp_servo.scenario.RATE_RANGE_HZ`.
        duration_s: Length of the run, s (wall clock), at most
            :data:`~qp_servo.scenario.MAX_DURATION_S`, or None: until stopped.
        hold_periods: The dead-man hold of each command, in periods, in
            (0, :data:`MAX_HOLD_PERIODS`].
        stale_periods: Periods without a new frame after which the arm rests.
        lost_timeout_s: Seconds without a usable target after which the arm rests, in
            (0, :data:`MAX_LOST_TIMEOUT_S`].
        dry_run: Run everything but send zero.
        first_frame_timeout_s: Seconds to wait for the camera's first frame.
        rest_deceleration: The rest ramp's deceleration, rad/s^2 (one value or one per
            joint); None: the scene's acceleration bounds, else
            :data:`~qp_servo.robots.rest_ramp.DEFAULT_DECELERATION`.
    """

    rate_hz: float = 50.0
    duration_s: float | None = 20.0
    hold_periods: float = 3.0
    stale_periods: int = 3
    lost_timeout_s: float = 0.5
    dry_run: bool = False
    first_frame_timeout_s: float = 5.0
    rest_deceleration: float | tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        for key in ("rate_hz", "hold_periods", "lost_timeout_s", "first_frame_timeout_s"):
            value = getattr(self, key)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise LiveError(f"{key} must be a positive number, got {value!r}")
        if self.duration_s is not None and not (
            math.isfinite(self.duration_s) and self.duration_s > 0.0
        ):
            raise LiveError(f"duration_s must be positive or None, got {self.duration_s!r}")
        if int(self.stale_periods) != self.stale_periods or self.stale_periods < 1:
            raise LiveError(f"stale_periods must be a whole number >= 1, got {self.stale_periods}")
        for key, most, unit in (
            ("hold_periods", MAX_HOLD_PERIODS, " periods"),
            ("lost_timeout_s", MAX_LOST_TIMEOUT_S, " s"),
        ):
            if getattr(self, key) > most:
                raise LiveError(f"{key} must be at most {most:g}{unit}, got {getattr(self, key):g}")
        check_duration_rate(self.duration_s, self.rate_hz, LiveError)

    @property
    def period(self) -> float:
        """:math:`T = 1/\\text{rate}`, s."""
        return 1.0 / self.rate_hz

    @property
    def n_steps(self) -> int | None:
        """Periods in the run (None: until stopped)."""
        if self.duration_s is None:
            return None
        return max(1, round(self.duration_s * self.rate_hz))
