r"""ViSP's servo options: the adaptive gain, continuous sequencing and the choice of
interaction matrix (``vpAdaptiveGain``, ``vpServo::computeControlLaw(t)``,
``vpServo::setInteractionMatrixType``).

Adaptive gain (:class:`AdaptiveGain`). The gain depends on the size of the command:

.. math::

    \lambda(x) = (\lambda_0 - \lambda_\infty)\,
        e^{-\frac{\lambda'_0}{\lambda_0 - \lambda_\infty} x} + \lambda_\infty,
    \qquad x = \|L^+ e\|_\infty

:math:`\lambda_0 = \lambda(0)` is the gain near the goal, :math:`\lambda_\infty` the
gain far from it, :math:`\lambda'_0` the slope at 0 (:math:`\lambda'(0) = -\lambda'_0`:
ViSP calls it the slope and gives it positive). :math:`x` is the infinity norm of the
gain-free twist :math:`L^+ e` (m and rad, optical frame), what ``vpServo`` passes to
its gain for an eye-in-hand camera (:math:`J_1 = L`); for an arm ViSP passes the joint
vector :math:`(L J)^+ e` instead, the same as ours only up to the arm's Jacobian.
The gain has the law's own units (1/s for a rate gain).

Continuous sequencing (Mansard & Chaumette 2007, eq. 17; :class:`Sequencing`). The
command starts from zero instead of jumping to its first value:

.. math::

    \dot q(t) = \dot q_\lambda(e(t)) - \dot q_\lambda(e(0))\, e^{-\mu t}

with :math:`\dot q_\lambda(e)` the law's command for error :math:`e` at the gain of
now (for the pseudo-inverse law :math:`-\lambda J_c^+ L^+ e`, ViSP's
:math:`-\lambda J^+ e + \lambda J^+(0) e(0) e^{-\mu t}`), :math:`t` in s since the law's
first command after a :meth:`~qp_servo.laws.base.Law.reset` and :math:`\mu` in 1/s
(ViSP recommends 4; 0 turns it off).

Interaction matrix (:func:`chosen_interaction`): at the ``current`` features and depth,
at the ``desired`` ones (:math:`L^*`), or their ``mean``
:math:`\tfrac12 (L + L^*)` (ViSP's ``CURRENT``, ``DESIRED`` and ``MEAN``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

#: The interaction-matrix choices of every law (ViSP's CURRENT, DESIRED, MEAN).
INTERACTION_CHOICES = ("current", "desired", "mean")


@dataclass(frozen=True)
class AdaptiveGain:
    r"""ViSP's adaptive gain :math:`\lambda(x)` (module docstring).

    Attributes:
        zero: :math:`\lambda_0`, the gain at :math:`x = 0`.
        infinity: :math:`\lambda_\infty < \lambda_0`, the gain as :math:`x \to \infty`.
        slope: :math:`\lambda'_0 > 0`, the decrease of the gain per unit of :math:`x`
            at 0.
    """

    zero: float
    infinity: float
    slope: float

    def __call__(self, x: float) -> float:
        """The gain at :math:`x \\ge 0` (between :math:`\\lambda_\\infty` and
        :math:`\\lambda_0`)."""
        a = self.zero - self.infinity
        return a * math.exp(-self.slope / a * x) + self.infinity

    def of_error(self, error: np.ndarray, interaction: np.ndarray) -> float:
        r"""The gain at :math:`x = \|L^+ e\|_\infty`."""
        return self(float(np.max(np.abs(np.linalg.pinv(interaction).dot(error)))))


def chosen_interaction(
    choice: str, desired: np.ndarray, current: Callable[[], np.ndarray]
) -> np.ndarray:
    """The interaction matrix of ``choice`` (:data:`INTERACTION_CHOICES`).

    Args:
        choice: ``current``, ``desired`` or ``mean``.
        desired: :math:`L^*`, at the desired features and depth.
        current: Computes :math:`L` at the current features and depth (not called for
            ``desired``).
    """
    if choice == "desired":
        return desired
    if choice == "mean":
        return 0.5 * (current() + desired)
    return current()


class Sequencing:
    r"""The continuous-sequencing term of a law (module docstring).

    Args:
        mu: :math:`\mu` in 1/s (positive).
    """

    def __init__(self, mu: float) -> None:
        self.mu = float(mu)
        self._start: tuple[float, tuple[np.ndarray, ...]] | None = None

    def reset(self) -> None:
        """Forget the start: the next call takes its own step as t = 0."""
        self._start = None

    def _decay(self, time_s: float, *kept: np.ndarray) -> tuple[float, tuple[np.ndarray, ...]]:
        r""":math:`e^{-\mu t}` and the arrays kept at t = 0 (these ones on the first call)."""
        if self._start is None:
            self._start = (float(time_s), tuple(np.array(k, dtype=float) for k in kept))
        t0, start = self._start
        return math.exp(-self.mu * (float(time_s) - t0)), start

    def term(
        self,
        time_s: float,
        error: np.ndarray,
        interaction: np.ndarray,
        jacobian_pinv: np.ndarray,
        command: Callable[[np.ndarray, np.ndarray], np.ndarray],
    ) -> np.ndarray:
        r""":math:`\dot q_\lambda(e(0))\, e^{-\mu t}` (n,), to subtract from a twist
        law's command.

        Args:
            time_s: The image's time (s); the first call after :meth:`reset` is t = 0.
            error, interaction: This step's e and L (kept on the first call).
            jacobian_pinv: :math:`J_c(q)^+` of this step (kept on the first call).
            command: The law's camera twist of (e, L) at this step's gain.
        """
        decay, (e0, l0, j0) = self._decay(time_s, error, interaction, jacobian_pinv)
        return j0.dot(command(e0, l0)) * decay

    def error_offset(self, time_s: float, error: np.ndarray) -> np.ndarray:
        r""":math:`e(0)\, e^{-\mu t}` (feature units), for a law that servoes
        :math:`\dot e = -\lambda (e - e(0) e^{-\mu t})` (the QP's feature task: the
        task-space form of eq. 17, zero at t = 0)."""
        decay, (e0,) = self._decay(time_s, error)
        return e0 * decay
