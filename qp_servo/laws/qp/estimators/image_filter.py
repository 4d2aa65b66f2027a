r"""Moving-target feed-forward: the feature motion caused by the target itself.

Between two frames the feature error changes because the camera moved and because
the target moved. The target's share is estimated as

.. math::

    z_k = \frac{e_k - e_{k-1}}{T} - L_k J_c(q_k) \frac{q_k - q_{k-1}}{T}

(the design's :math:`L J \dot q_{k-1}`, with the measured joint displacement in place
of the command so that servo lag is not mistaken for target motion; "q_k - q_{k-1}"
is the robot's :meth:`~qp_servo.robots.base.Kinematics.displacement`, which for a
free camera is the SE(3) logarithm of its pose change, not the difference of its pose
coordinates), and filtered per
feature coordinate by a constant-velocity Kalman filter with state
:math:`x = (\dot e_{target}, \ddot e_{target})`:

.. math::

    x_{k+1} = \begin{bmatrix}1 & T\\0 & 1\end{bmatrix} x_k + w_k, \quad
    Q = q_c \begin{bmatrix}T^3/3 & T^2/2\\T^2/2 & T\end{bmatrix}, \quad
    z_k = x_{k,0} + n_k, \quad R = \sigma_z^2 .

:math:`\sigma_z` follows from the pixel noise: a position noise :math:`\sigma` px gives
a finite-difference noise :math:`\sqrt{2}\sigma/T` px/s; :math:`q_c` is the spectral
density of the target's image jerk (px²/s⁵). Both are given in pixels and divided by
the descriptor's pixel scale per coordinate. As in ViSP's Kalman-filtered tracking
example; the filter state is reset when the target is lost.
"""

from __future__ import annotations

import numpy as np


class TargetMotionFilter:
    """Constant-velocity Kalman filter of the target-induced feature velocity.

    Args:
        size: Number of feature coordinates.
        period: Control period T in s.
        scale: Pixels per feature unit, per coordinate.
        pixel_noise_px: Assumed position noise sigma of a feature, in px.
        jerk_px: sqrt of q_c, the target's image jerk density, in px/s^(5/2).
        displacement: ``(q_from, q_to) ->`` the motion in the coordinates ``camera_motion``
            maps (:meth:`~qp_servo.robots.base.Kinematics.displacement`); None:
            ``q_to - q_from``.
    """

    def __init__(
        self,
        size: int,
        period: float,
        scale: np.ndarray,
        pixel_noise_px: float = 0.5,
        jerk_px: float = 200.0,
        displacement=None,
    ) -> None:
        self.size = size
        #: (q_from, q_to) -> the motion J_c maps (default q_to - q_from).
        self.displacement = displacement or (lambda q_from, q_to: q_to - q_from)
        self.period = float(period)
        scale = np.asarray(scale, dtype=float)
        t = self.period
        self.r = (np.sqrt(2.0) * pixel_noise_px / t / scale) ** 2  # (size,)
        qc = (jerk_px / scale) ** 2
        self.q = qc[:, None, None] * np.array([[t**3 / 3, t**2 / 2], [t**2 / 2, t]])
        # Gain sequence after initialisation (see _gain): covariance entries
        # (p00, p01, p11) per coordinate, starting from diag(R, R/T^2).
        self._gains: list[tuple[np.ndarray, np.ndarray]] = []
        self._p = (self.r.copy(), np.zeros(size), self.r / t**2)
        self._converged = False
        self.reset()

    def reset(self) -> None:
        """Forget the estimate (e.g. after the target was lost)."""
        self.x = np.zeros((self.size, 2))
        self.initialised = False
        self._updates = 0  # Kalman updates since the filter was (re)initialised.
        self._previous: tuple[np.ndarray, np.ndarray, float] | None = None

    @property
    def estimate(self) -> np.ndarray:
        """The filtered target-induced feature velocity (feature units/s)."""
        return self.x[:, 0].copy()

    def predict(self, delay_s: float) -> np.ndarray:
        """The estimate extrapolated ``delay_s`` ahead with the filter's own rate state."""
        return self.x[:, 0] + delay_s * self.x[:, 1]

    def _gain(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Kalman gain (k0, k1) of the n-th update after initialisation.

        The covariance recursion does not depend on the measurements, so the gains
        are computed once, from the initial covariance diag(R, R/T^2), cached, and
        frozen once they have converged (the steady-state filter).
        """
        while len(self._gains) <= n and not self._converged:
            p00, p01, p11 = self._p
            t = self.period
            # Predict: P <- F P F^T + Q with F = [[1, T], [0, 1]].
            p00 = p00 + 2 * t * p01 + t * t * p11 + self.q[:, 0, 0]
            p01 = p01 + t * p11 + self.q[:, 0, 1]
            p11 = p11 + self.q[:, 1, 1]
            # Update with H = [1, 0]: K = P H^T / (P00 + R), P <- (I - K H) P.
            k0, k1 = p00 / (p00 + self.r), p01 / (p00 + self.r)
            self._p = (p00 - k0 * p00, p01 - k0 * p01, p11 - k1 * p01)
            if self._gains and np.allclose(self._gains[-1], (k0, k1), rtol=1e-12, atol=0.0):
                self._converged = True
            self._gains.append((k0, k1))
        return self._gains[min(n, len(self._gains) - 1)]

    def update(
        self,
        error: np.ndarray,
        camera_motion: np.ndarray | None,
        q: np.ndarray,
        time_s: float | None = None,
    ) -> np.ndarray:
        """Feed a frame's error and the features' camera-induced rate.

        Args:
            error: e_k (size,).
            camera_motion: L_k J_c(q_k) (size x nv), or None.
            q: Joint positions when the frame was taken.
            time_s: Time of the frame (None: one period after the previous one). After
                missing frames the measurement spans the whole gap and the state is
                predicted over it (the gain is that of one update).

        Returns:
            The filtered estimate of the target-induced feature velocity.
        """
        previous = self._previous
        if time_s is None:
            time_s = self.period if previous is None else previous[2] + self.period
        self._previous = (error.copy(), q.copy(), float(time_s))
        if previous is None or camera_motion is None:
            return self.estimate
        e_prev, q_prev, t_prev = previous
        gap = max(float(time_s) - t_prev, 1e-9)
        z = (error - e_prev) / gap - camera_motion @ self.displacement(q_prev, q) / gap
        if not self.initialised:
            self.x[:, 0], self.x[:, 1] = z, 0.0
            self.initialised = True
            self._updates = 0
            return self.estimate
        k0, k1 = self._gain(self._updates)
        self._updates += 1
        self.x[:, 0] += gap * self.x[:, 1]  # Predict over the gap: x <- F x.
        innovation = z - self.x[:, 0]
        self.x[:, 0] += k0 * innovation
        self.x[:, 1] += k1 * innovation
        return self.estimate
