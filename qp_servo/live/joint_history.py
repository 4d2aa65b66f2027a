r"""The joints at a past time: a short history of the robot's readings, interpolated.

A real camera's frame comes without the joints it was taken at; the law pairs its
features with them (:attr:`~qp_servo.laws.base.Observation.image_q`: the camera's pose
when the image was taken, from the encoders). The loop keeps each period's reading
:math:`(t_j, q_j)` (its clock) and takes

.. math::

    q(t) = q_j + \frac{t - t_j}{t_{j+1} - t_j}(q_{j+1} - q_j), \quad t_j \le t \le t_{j+1},

the first or last reading outside the history's span.
"""

from __future__ import annotations

from collections import deque

import numpy as np

#: Readings kept (at 50 Hz, 1.3 s: longer than any camera's latency).
HISTORY_LENGTH = 64


class JointHistory:
    """The last :data:`HISTORY_LENGTH` joint readings and their times (module docstring)."""

    def __init__(self, length: int = HISTORY_LENGTH) -> None:
        self._times: deque[float] = deque(maxlen=length)
        self._q: deque[np.ndarray] = deque(maxlen=length)

    def add(self, time_s: float, q: np.ndarray) -> None:
        """A reading at ``time_s`` (s, non-decreasing)."""
        self._times.append(float(time_s))
        self._q.append(np.array(q, dtype=float))

    def at(self, time_s: float) -> np.ndarray | None:
        """:math:`q(t)` (a new array), or None before the first reading."""
        times, qs = self._times, self._q
        if not times:
            return None
        if time_s <= times[0]:
            return qs[0].copy()
        for j in range(len(times) - 1, 0, -1):
            if times[j - 1] <= time_s:
                if time_s >= times[j]:
                    return qs[j].copy()
                span = times[j] - times[j - 1]
                w = (time_s - times[j - 1]) / span if span > 0.0 else 1.0
                return qs[j - 1] + w * (qs[j] - qs[j - 1])
        return qs[0].copy()
