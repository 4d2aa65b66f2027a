r"""A cost on the change of joint velocity between control steps.

Residual :math:`\sqrt{\rho}\,(\Delta q - T \dot q_{prev})`, i.e.
:math:`\rho T^2 \|\dot q - \dot q_{prev}\|^2`: it penalises commanded joint
acceleration, the paper's jitter, without forbidding it.
"""

from __future__ import annotations

import mink
import numpy as np


class SmoothnessTask(mink.Task):
    """Penalise :math:`\\dot q - \\dot q_{prev}`.

    Args:
        nv: Number of joints.
        weight: :math:`\\sqrt{\\rho}` (same units as the feature task's pixels per rad).
        period: Control period T in s.
    """

    def __init__(self, nv: int, weight: float, period: float) -> None:
        if weight < 0.0:
            raise mink.InvalidGain("smoothness weight must be >= 0")
        super().__init__(cost=np.full(nv, float(weight)), gain=1.0)
        self.period = float(period)
        self.previous = np.zeros(nv)
        self._jacobian = np.eye(nv)

    def compute_error(self, configuration: mink.Configuration) -> np.ndarray:
        return -self.period * self.previous

    def compute_jacobian(self, configuration: mink.Configuration) -> np.ndarray:
        return self._jacobian

    def compute_qp_residual(self, configuration: mink.Configuration):
        return self.cost[:, None] * self._jacobian, self.cost * self.period * self.previous, 0.0
