r"""The wall-clock loop's metrics: the simulated loop's (:mod:`qp_servo.metrics`, the
same definitions), read from the robot's measured state, plus the loop's timing.

Differences from the simulated loop's keys:

- ``velocity_limit_violations`` counts the periods where a *measured* joint velocity
  exceeds its bound by more than :data:`MEASURED_VELOCITY_TOLERANCE` (relative): the
  commands are checked before they leave (:mod:`.safety`), so only the robot's own
  state can cross. ``joint_limit_violations`` is the measured q's, as in simulation.
- Ground-truth metrics (``center_error_px``, ``depth_error_m``, ``retreat_m``,
  ``settling_time_s``) need a camera that knows the truth (the rendered eye); with a
  real camera they are null.

Added (:data:`LIVE_METRIC_KEYS`):

- ``late_periods``: periods whose command was sent after the period's end
  :math:`t_0 + (k+1)T`, plus deadlines skipped because the loop was still busy (a
  late period is counted, not made up);
- ``latency_ms_p50`` / ``_p99`` / ``_max``: frame-to-command latency, from the
  frame's capture time to the command's send time, over periods with a new frame;
- ``velocity_peak_ratio``: :math:`\max_{k,i} |\dot q_{k,i}| / \dot q_{max,i}`, measured;
- ``refused_commands``: the law's commands that were not sent (non-finite, over a
  bound: :mod:`.safety`); ``rest_periods``: periods the watchdog or a refusal
  rested the arm; ``stale_periods``: periods without a new frame;
- ``robot_time_s``: the robot's clock from the first period to the last;
  ``wall_time_s``: the machine's monotonic clock over the same span;
  ``realtime_factor``: their ratio, robot seconds per wall second (franky-sim runs
  slower than real time under load). Periods, deadlines and latencies are on the
  loop's clock: the wall clock, or the robot's (:class:`~.clock.RobotClock`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..metrics import MetricsAccumulator
from ..records.step_record import StepRecord
from ..robots.limits import ArmLimits

#: Relative excess of a measured velocity over its bound counted as a crossing (the
#: servos track a command at the bound with a small overshoot).
MEASURED_VELOCITY_TOLERANCE = 0.02

#: The live keys, after :data:`~qp_servo.metrics.METRIC_KEYS`, in order.
LIVE_METRIC_KEYS = (
    "late_periods",
    "latency_ms_p50",
    "latency_ms_p99",
    "latency_ms_max",
    "velocity_peak_ratio",
    "refused_commands",
    "rest_periods",
    "stale_periods",
    "skipped_periods",
    "robot_time_s",
    "realtime_factor",
)


@dataclass(frozen=True)
class PeriodTiming:
    """The timing of one control period (times on the loop's clock, s from its t0).

    Attributes:
        step: The period's index k (its deadline is :math:`kT`).
        start_s: When its work started.
        sent_s: When its command was sent.
        frame_time_s: The capture time of the frame it used.
        new_frame: Whether that frame was new this period.
        robot_time_s: The robot's clock when its state was read.
        late: Sent after the period's end, :math:`(k+1)T`.
        skipped: Deadlines skipped after it (the loop was still busy).
        mode: ``servo`` (the law's command), ``rest`` (the ramp: the watchdog), or
            ``refused`` (the law's command was refused; the ramp instead). In a dry run
            what would have been sent: zero was.
        wall_s: When it started on the machine's monotonic clock (``time.monotonic``),
            s: the loop's clock may be the robot's (:class:`~.clock.RobotClock`).
    """

    step: int
    start_s: float
    sent_s: float
    frame_time_s: float
    new_frame: bool
    robot_time_s: float
    late: bool
    skipped: int
    mode: str
    wall_s: float = math.nan


def period_counts(metrics: Mapping[str, Any], rate_hz: float, planned: int | None = None) -> str:
    """The periods of a run's ``metrics`` (:meth:`LiveMetrics.summary`) at ``rate_hz``
    (Hz) in words: the deadlines passed (as the progress counts them; ``planned``, when
    the run ended before it, is said too), those run and those skipped, and the late
    ones (the skipped among them), e.g. ``1000 periods at 50 Hz (908 run; 92 skipped,
    ...), 184 late``."""
    run = int(metrics.get("steps") or 0)
    skipped = int(metrics.get("skipped_periods") or 0)
    late = metrics.get("late_periods") or 0
    covered = run + skipped
    of = f" of {planned}" if planned is not None and covered != planned else ""
    head = f"{covered}{of} periods at {rate_hz:g} Hz"
    if skipped:
        head += f" ({run} run; {skipped} skipped, the loop still busy at their deadline)"
    return f"{head}, {late} late"


def _percentile(values: list[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


class LiveMetrics(MetricsAccumulator):
    """:class:`~qp_servo.metrics.MetricsAccumulator` with measured velocity crossings
    and the loop's timing (:meth:`add_period`).

    Args:
        limits: The law's bounds.
        rate_hz: The control rate.
        tolerance: :data:`MEASURED_VELOCITY_TOLERANCE`.
        image_size: The camera's (width, height), px (``image_margin_px_min``).
    """

    def __init__(
        self,
        limits: ArmLimits,
        rate_hz: float,
        tolerance: float = MEASURED_VELOCITY_TOLERANCE,
        image_size: tuple[int, int] | None = None,
    ) -> None:
        super().__init__(limits, rate_hz, image_size)
        self.tolerance = float(tolerance)
        self.periods: list[PeriodTiming] = []
        self.peak_ratio = 0.0
        self.refused = 0

    def __call__(self, record: StepRecord) -> None:
        super().__call__(record)
        measured = np.asarray(record.qdot, dtype=float)
        self.velocity_violation[-1] = self.limits.velocity_violation(measured, self.tolerance)
        ratio = np.abs(measured) / self.limits.qdot_max
        if ratio.size and np.all(np.isfinite(ratio)):
            self.peak_ratio = max(self.peak_ratio, float(np.max(ratio)))

    def add_period(self, timing: PeriodTiming) -> None:
        """Record one period's timing (the loop calls it after each period)."""
        self.periods.append(timing)

    def summary(self) -> dict:
        """The simulated loop's metrics and :data:`LIVE_METRIC_KEYS`."""
        out = super().summary()
        if not any(math.isfinite(c) for c in self.center):
            for key in ("retreat_m", "settling_time_s"):
                out[key] = None  # No ground truth (a real camera).
        periods = self.periods
        latencies = [1e3 * (p.sent_s - p.frame_time_s) for p in periods if p.new_frame]
        several = len(periods) > 1
        wall = periods[-1].wall_s - periods[0].wall_s if several else 0.0
        robot = periods[-1].robot_time_s - periods[0].robot_time_s if several else 0.0
        out |= {
            "late_periods": sum(p.late for p in periods) + sum(p.skipped for p in periods),
            "latency_ms_p50": _percentile(latencies, 50.0),
            "latency_ms_p99": _percentile(latencies, 99.0),
            "latency_ms_max": max(latencies) if latencies else None,
            "velocity_peak_ratio": self.peak_ratio,
            "refused_commands": sum(p.mode == "refused" for p in periods),
            "rest_periods": sum(p.mode in ("rest", "refused") for p in periods),
            "stale_periods": sum(not p.new_frame for p in periods),
            "skipped_periods": sum(p.skipped for p in periods),
            "robot_time_s": robot,
            "realtime_factor": robot / wall if wall > 0.0 else None,
            "wall_time_s": wall,
        }
        return out
