r"""A mink task for image features.

With :math:`\Delta q = T \dot q` (mink's QP variable, :math:`T` the control period),
the task's residual is

.. math::

    W \big( L J_c(q) \, \Delta q + T (\lambda e + \dot e_{target}) \big)

so that minimising it asks for the closed loop
:math:`\dot e = L J_c \dot q + \dot e_{target} = -\lambda e`: exponential decay of the
feature error :math:`e = s - s^*` at the rate :math:`\lambda` (1/s), with the target's
own feature motion :math:`\dot e_{target}` (the feed-forward) cancelled. :math:`L` is
the descriptor's interaction matrix, :math:`J_c` the camera Jacobian (optical frame,
from the robot's kinematics), :math:`W` a diagonal weight that expresses
every feature coordinate in pixels
(:attr:`~qp_servo.targets.base.FeatureDescriptor.pixel_scale`).

The features are measured from the image, not computed from q: the QP law sets
them each step with :meth:`FeatureTask.set_features`; :meth:`compute_qp_residual` then
builds the Jacobian and error once per step.
"""

from __future__ import annotations

import mink
import numpy as np

from ...base import FeatureState


class FeatureTask(mink.Task):
    """Drive the image feature error to zero at the rate ``gain_per_s``.

    Args:
        weight: Diagonal weight W (k,), feature units to pixels.
        gain_per_s: :math:`\\lambda` in 1/s.
        period: Control period T in s.
    """

    def __init__(self, weight: np.ndarray, gain_per_s: float, period: float) -> None:
        super().__init__(cost=np.asarray(weight, dtype=float), gain=1.0, lm_damping=0.0)
        # W as a column and -W, for the residual (the weight is fixed at construction).
        self._cost_column = self.cost[:, None].copy()
        self._minus_cost = -self.cost
        self.gain_per_s = float(gain_per_s)
        self.period = float(period)
        self.state: FeatureState | None = None
        self.feedforward = np.zeros(len(self.cost))
        self.task_jacobian: np.ndarray | None = None
        #: Subtracted from e before the gain (continuous sequencing's
        #: :math:`e(0) e^{-\mu t}`, :mod:`~qp_servo.laws.gains`); None: nothing.
        self.error_offset: np.ndarray | None = None

    def servo_error(self) -> np.ndarray:
        """The error the gain acts on: e, less :attr:`error_offset` if set."""
        assert self.state is not None, "set_features() first"
        if self.error_offset is None:
            return self.state.error
        return self.state.error - self.error_offset

    def set_features(
        self,
        state: FeatureState,
        feedforward: np.ndarray | None = None,
        task_jacobian: np.ndarray | None = None,
    ) -> None:
        """This step's features.

        Args:
            state: Features, error and interaction matrix.
            feedforward: :math:`\\dot e_{target}` in feature units/s (None: zero).
            task_jacobian: :math:`L J_c(q)` (k x nv of the law's model).
        """
        self.state = state
        self.feedforward = np.zeros(len(state.error)) if feedforward is None else feedforward
        self.task_jacobian = task_jacobian

    def compute_error(self, configuration: mink.Configuration) -> np.ndarray:
        r"""The per-step error :math:`T(\lambda e + \dot e_{target})` (feature units)."""
        assert self.state is not None, "set_features() first"
        return self.period * (self.gain_per_s * self.servo_error() + self.feedforward)

    def compute_jacobian(self, configuration: mink.Configuration) -> np.ndarray:
        r""":math:`L J_c(q)`, (k x nv)."""
        assert self.task_jacobian is not None, "set_features() first"
        return self.task_jacobian

    def compute_qp_residual(self, configuration: mink.Configuration):
        r"""mink's weighted residual :math:`(W L J_c,\ -W\,T(\lambda e + \dot e_{target}),
        0)` (gain 1, no Levenberg-Marquardt term)."""
        error = self.compute_error(configuration)
        jacobian = self.compute_jacobian(configuration)
        return self._cost_column * jacobian, self._minus_cost * error, 0.0
