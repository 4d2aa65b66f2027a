r"""Joint acceleration limit: a bound on the change of velocity between steps.

.. math::

    |\dot q - \dot q_{prev}| \le a_{max} T
    \iff T(\dot q_{prev} - a_{max}T) \le \Delta q \le T(\dot q_{prev} + a_{max}T)

(mink 1.3 has no acceleration limit.) It is always feasible together with the
velocity limit while :math:`\dot q_{prev}` is within its bounds.
"""

from __future__ import annotations

import mink
import numpy as np


class AccelerationLimit(mink.Limit):
    """|qdot - qdot_prev| <= a_max T, per joint.

    Args:
        a_max: Joint acceleration bounds (nv,) in rad/s^2.
    """

    def __init__(self, a_max: np.ndarray) -> None:
        a_max = np.asarray(a_max, dtype=float)
        if np.any(a_max <= 0.0):
            raise mink.LimitDefinitionError("acceleration bounds must be positive")
        self.a_max = a_max
        self.previous = np.zeros(len(a_max))
        nv = len(a_max)
        self._g = np.vstack([np.eye(nv), -np.eye(nv)])
        self._steps: tuple[float, np.ndarray] | None = None  # (T, (a_max T, a_max T)).

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float):
        # h = (T(qdot_prev + a_max T), -T(qdot_prev - a_max T)) computed as
        # T((qdot_prev, -qdot_prev) + (a_max T, a_max T)): the same bits (negation is
        # exact, and -(x - y) = -x + y), in three operations. G qdot_prev is
        # (qdot_prev, -qdot_prev) exactly (one nonzero product of +-1 per row).
        if self._steps is None or self._steps[0] != dt:
            step = self.a_max * dt
            self._steps = (dt, np.concatenate([step, step]))
        h = self._g @ self.previous
        h += self._steps[1]
        h *= dt
        return mink.Constraint(G=self._g, h=h)
