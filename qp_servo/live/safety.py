r"""What keeps the arm safe whatever the law says: the command check, the rest ramp, and
the watchdog of the camera and the target.

- A command leaves only if :func:`~qp_servo.robots.driver.check_command` accepts it:
  finite, of the right shape, each :math:`|\dot q_i| \le \dot q_{max,i}(1 + 10^{-6})`
  (clipped to the bound within that tolerance). :func:`checked_command` says why not.
- The rest ramp (:func:`rest_step`) brings the last command to rest within the
  deceleration bounds :math:`a_i`, uniformly (every joint reaches zero together, so
  the arm decelerates along its path): with :math:`r_k = \max_i |\dot q_{k,i}|/a_i`
  the time to rest, :math:`\dot q_{k+1} = \dot q_k \max(0, 1 - T/r_k)`, so
  :math:`r_{k+1} = r_k - T`: a linear ramp to zero in :math:`\lceil r_0/T \rceil`
  periods.
- The :class:`Watchdog` asks for rest when no new frame has come for
  ``stale_periods`` control periods (a frozen camera) or the target has not been
  usable for longer than ``lost_timeout_s`` (in the frames' time).
"""

from __future__ import annotations

import math

import numpy as np

from ..exceptions import DriverError
from ..robots.driver import check_command
from ..robots.limits import ArmLimits

#: Why the watchdog rests the arm: no new frame, or the target lost too long.
REST_CAMERA, REST_LOST = "camera", "lost"


def checked_command(qdot: np.ndarray, limits: ArmLimits) -> tuple[np.ndarray | None, str | None]:
    """``(command, None)`` if ``qdot`` may be sent (clipped within the tolerance), else
    ``(None, why)`` with one line saying why not."""
    try:
        return check_command(qdot, limits), None
    except DriverError as exc:
        return None, str(exc)


def rest_step(qdot: np.ndarray, deceleration: np.ndarray, period: float) -> np.ndarray:
    r"""The next command of the rest ramp from ``qdot`` (module docstring).

    Args:
        qdot: The last command sent (n,), rad/s (finite).
        deceleration: :math:`a_i` (n,), rad/s^2, positive.
        period: :math:`T`, s.

    Returns:
        :math:`\dot q (1 - T/r)`, zero once :math:`r \le T (1 + 10^{-9})`.
    """
    qdot = np.asarray(qdot, dtype=float)
    to_rest = float(np.max(np.abs(qdot) / deceleration)) if qdot.size else 0.0
    if to_rest <= period * (1.0 + 1e-9):  # (The tolerance: r_k - T rounds.)
        return np.zeros_like(qdot)
    return qdot * (1.0 - period / to_rest)


class Watchdog:
    """Decides, every control period, whether the arm must rest (module docstring).

    Args:
        stale_periods: Periods without a new frame after which the camera is stalled.
        lost_timeout_s: Seconds (frame time) without a usable target after which it is
            lost; measured from the run's start until it is first seen.
    """

    def __init__(self, stale_periods: int = 3, lost_timeout_s: float = 0.5) -> None:
        if int(stale_periods) != stale_periods or stale_periods < 1:
            raise ValueError(f"stale_periods must be a whole number >= 1, got {stale_periods}")
        if not (math.isfinite(lost_timeout_s) and lost_timeout_s > 0.0):
            raise ValueError(f"lost_timeout_s must be positive, got {lost_timeout_s}")
        self.stale_periods = int(stale_periods)
        self.lost_timeout_s = float(lost_timeout_s)
        self.reset(0, 0.0)

    def reset(self, step: int, time_s: float) -> None:
        """Start watching at control period ``step`` and frame time ``time_s``."""
        self._last_new = step
        self._last_seen = time_s

    def update(self, step: int, new_frame: bool, frame_time_s: float, seen: bool) -> str | None:
        """This period's verdict.

        Args:
            step: The control period's index.
            new_frame: Whether a new frame came this period.
            frame_time_s: The newest frame's capture time, s.
            seen: Whether the target is usable in that frame (ignored without a new one).

        Returns:
            :data:`REST_CAMERA`, :data:`REST_LOST`, or None (the law may drive).
        """
        if new_frame:
            self._last_new = step
            if seen:
                self._last_seen = frame_time_s
        if step - self._last_new >= self.stale_periods:
            return REST_CAMERA
        if frame_time_s - self._last_seen > self.lost_timeout_s:
            return REST_LOST
        return None
