r"""The feature task with its feedback scaled to fit the velocity and acceleration
bounds, so that a saturated step keeps the direction of the ideal one.

The plain :class:`~.feature_task.FeatureTask` asks for :math:`\dot e = -\lambda e`.
Far from the goal that rate is beyond the joints' bounds, and the QP then returns
the bounded step that best fits it *in the weighted least-squares sense*: a
different direction, which trades the coordinates against each other by their
weights (a half turn of a marker, weighted :math:`f` px per rad, is bought with
hundreds of pixels of sideways error and any joint that adds a little rotation,
until one stops at its limit). This task asks instead for

.. math::

    \dot e = -\alpha \lambda e + \dot e_{target}, \qquad \alpha \in (0, 1],

with :math:`\alpha` the largest value for which the step the QP would take without
its inequalities, :math:`\Delta q^*(\alpha) = \alpha\, d + d_0` (linear in
:math:`\alpha`: the minimiser of the feature task, its feedback scaled by
:math:`\alpha`, plus the other tasks, the damping and smoothness :attr:`others`),

.. math::

    H = A^T A + \textstyle\sum_i W_i^T W_i + \mu I, \qquad
    d = -H^{-1} A^T W T \lambda e, \qquad
    d_0 = H^{-1} \big(\textstyle\sum_i W_i^T e_i - A^T W T \dot e_{target}\big),

(:math:`A = W L J_c`; :math:`(W_i, e_i, \mu_i)` the other tasks' residuals) stays
within the velocity bounds :math:`|\Delta q^*| \le T \dot q_{max}` and the
acceleration bounds :math:`|\Delta q^* - T\dot q_{prev}| \le a_{max} T^2` (each joint
gives an interval of :math:`\alpha`; their intersection with :math:`[\alpha_{min}, 1]`,
its largest point; where the intersection is empty, the velocity bounds alone). The
damping in :math:`H` keeps :math:`d` bounded near a singularity of :math:`L J_c` (a
bare pseudo-inverse there asks for an unbounded step and :math:`\alpha \to 0`: the
law stalls). Task scaling in
the sense of Chiaverini (1997): the error then decays along the same path in feature
space as the unbounded law's, only slower, :math:`e_{k+1} = (1 - \alpha_k\lambda T)
e_k`. For the 2.5-D features that path is a straight line of the marker centre in
the image and a geodesic of the rotation. The joint limits and the visibility limit
stay constraints of the QP (the reference may then be left, and the step is the QP's).
"""

from __future__ import annotations

from collections.abc import Sequence

import mink
import numpy as np
from mink.tasks import BaseTask

from .feature_task import FeatureTask

#: Smallest scale: a step that no bound allows at all is still asked for a little.
MIN_SCALE = 1e-3


class ScaledFeatureTask(FeatureTask):
    """:class:`~.feature_task.FeatureTask` with the feedback scaled (module docstring).

    Args:
        weight, gain_per_s, period: As :class:`~.feature_task.FeatureTask`.
        qdot_max: Velocity bounds (nv,) of the law's model, rad/s (0 on held dofs).
        a_max: Acceleration bounds (nv,) rad/s^2, or None.
        others: The law's other tasks (residual form: damping, smoothness), whose
            terms enter the unconstrained step of the module docstring.

    The law sets :attr:`previous` (:math:`\\dot q_{prev}`, nv) every step; :attr:`scale`
    is the last step's :math:`\\alpha`.
    """

    def __init__(
        self,
        weight: np.ndarray,
        gain_per_s: float,
        period: float,
        qdot_max: np.ndarray,
        a_max: np.ndarray | None = None,
        others: Sequence[BaseTask] = (),
    ) -> None:
        super().__init__(weight, gain_per_s, period)
        self.qdot_max = np.asarray(qdot_max, dtype=float)
        self.a_max = None if a_max is None else np.asarray(a_max, dtype=float)
        self.previous = np.zeros(len(self.qdot_max))
        self.scale = 1.0
        self.others = tuple(others)

    def compute_error(self, configuration: mink.Configuration) -> np.ndarray:
        assert self.state is not None, "set_features() first"
        t = self.period
        return t * (self.scale * self.gain_per_s * self.servo_error() + self.feedforward)

    def compute_qp_residual(self, configuration: mink.Configuration):
        assert self.state is not None and self.task_jacobian is not None, "set_features() first"
        a = self._cost_column * self.task_jacobian
        t = self.period
        hessian = a.T @ a
        rhs = np.zeros(a.shape[1])
        for task in self.others:
            w, e, mu = task.compute_qp_residual(configuration)
            hessian += w.T @ w
            hessian.flat[:: a.shape[1] + 1] += mu
            rhs += w.T @ e
        hessian.flat[:: a.shape[1] + 1] += 1e-12  # build_ik's own damping.
        d = -np.linalg.solve(hessian, a.T @ (self.cost * t * self.gain_per_s * self.servo_error()))
        d_0 = np.linalg.solve(hessian, rhs - a.T @ (self.cost * t * self.feedforward))
        self.scale = self._largest_scale(d, d_0)
        return super().compute_qp_residual(configuration)

    def _largest_scale(self, d: np.ndarray, d_ff: np.ndarray) -> float:
        """The largest alpha in [MIN_SCALE, 1] with alpha d + d_ff within the bounds."""
        t = self.period
        velocity = _interval(d, d_ff, -t * self.qdot_max, t * self.qdot_max)
        lo, hi = max(velocity[0], MIN_SCALE), min(velocity[1], 1.0)
        if self.a_max is not None:
            centre = t * self.previous
            step = self.a_max * t * t
            accel = _interval(d, d_ff, centre - step, centre + step)
            both = max(lo, accel[0]), min(hi, accel[1])
            if both[0] <= both[1]:
                lo, hi = both
        return float(max(hi, MIN_SCALE)) if hi >= lo else MIN_SCALE


def _interval(d: np.ndarray, offset: np.ndarray, lower: np.ndarray, upper: np.ndarray):
    """The interval of alpha with lower <= alpha d + offset <= upper for every entry."""
    lo, hi = -np.inf, np.inf
    moving = np.abs(d) > 1e-15
    if np.any(~moving & ((offset < lower - 1e-15) | (offset > upper + 1e-15))):
        return (np.inf, -np.inf)  # A joint out of bounds whatever alpha: empty.
    dm, om = d[moving], offset[moving]
    a, b = (lower[moving] - om) / dm, (upper[moving] - om) / dm
    if dm.size:
        lo = float(np.max(np.minimum(a, b)))
        hi = float(np.min(np.maximum(a, b)))
    return (lo, hi)
