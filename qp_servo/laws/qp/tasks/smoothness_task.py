r"""A cost on the change of joint velocity between control steps (the paper's jitter).

Residual :math:`\sqrt{\rho}\,(\Delta q - T \dot q_{prev})`, i.e.
:math:`\rho T^2 \|\dot q - \dot q_{prev}\|^2`: it penalises commanded joint
acceleration without forbidding it, and filters pixel noise and feed-forward noise
out of the command.

It also keeps velocity alive in the feature task's null space: with the damping task
(weight :math:`\sqrt{\mu}`) alone acting there, a null-space velocity decays per step
by :math:`\rho/(\rho + \mu)`, i.e. with a time constant
:math:`\tau = -T/\ln(\rho/(\rho+\mu)) \approx T(\rho/\mu + 1/2)`. The QP law's
defaults (:math:`\sqrt\rho` = 400, :math:`\sqrt\mu` = 60 px per rad,
:class:`~qp_servo.laws.qp.settings.QPSettings`) give :math:`\rho/\mu \approx 44`,
so :math:`\tau \approx` 0.9 s at 50 Hz: a null-space velocity left by a transient
dies out in a few seconds; a larger :math:`\rho/\mu` lets the arm drift for longer.
"""

from __future__ import annotations

import mink
import numpy as np


class SmoothnessTask(mink.Task):
    """Penalise :math:`\\dot q - \\dot q_{prev}`.

    Args:
        nv: Number of joints.
        weight: :math:`\\sqrt{\\rho}` in px per rad of step displacement.
        period: Control period T in s.
    """

    def __init__(self, nv: int, weight: float, period: float) -> None:
        if weight < 0.0:
            raise mink.InvalidGain("smoothness weight must be >= 0")
        super().__init__(cost=np.full(nv, float(weight)), gain=1.0)
        self.period = float(period)
        self.previous = np.zeros(nv)
        self._jacobian = np.eye(nv)
        # The weighted Jacobian sqrt(rho) I and sqrt(rho) T do not change: computed once.
        self._weighted_jacobian = self.cost[:, None] * self._jacobian
        self._cost_period = self.cost * self.period

    def compute_error(self, configuration: mink.Configuration) -> np.ndarray:
        return -self.period * self.previous

    def compute_jacobian(self, configuration: mink.Configuration) -> np.ndarray:
        return self._jacobian

    def compute_qp_residual(self, configuration: mink.Configuration):
        return self._weighted_jacobian, self._cost_period * self.previous, 0.0
