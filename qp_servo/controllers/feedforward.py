r"""Moving-target feed-forward: the feature motion caused by the target itself.

Between two frames the feature error changes because the camera moved and because
the target moved. The target's share is estimated as

.. math::

    z_k = \frac{e_k - e_{k-1}}{T} - L_k J_c(q_k) \frac{q_k - q_{k-1}}{T}

(the design's :math:`L J \dot q_{k-1}`, with the measured joint displacement in place
of the command so that servo lag is not mistaken for target motion), and filtered per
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
    """

    def __init__(
        self,
        size: int,
        period: float,
        scale: np.ndarray,
        pixel_noise_px: float = 0.5,
        jerk_px: float = 200.0,
    ) -> None:
        self.size = size
        self.period = float(period)
        scale = np.asarray(scale, dtype=float)
        t = self.period
        self.r = (np.sqrt(2.0) * pixel_noise_px / t / scale) ** 2  # (size,)
        qc = (jerk_px / scale) ** 2
        self.q = qc[:, None, None] * np.array([[t**3 / 3, t**2 / 2], [t**2 / 2, t]])
        self.f = np.array([[1.0, t], [0.0, 1.0]])
        self.reset()

    def reset(self) -> None:
        """Forget the estimate (e.g. after the target was lost)."""
        self.x = np.zeros((self.size, 2))
        self.p = np.zeros((self.size, 2, 2))
        self.initialised = False
        self._previous: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def estimate(self) -> np.ndarray:
        """The filtered target-induced feature velocity (feature units/s)."""
        return self.x[:, 0].copy()

    def update(
        self, error: np.ndarray, camera_motion: np.ndarray | None, q: np.ndarray
    ) -> np.ndarray:
        """Feed this step's error and the features' camera-induced rate.

        Args:
            error: e_k (size,).
            camera_motion: L_k J_c(q_k) (size x nv), or None.
            q: Measured joints q_k.

        Returns:
            The filtered estimate of the target-induced feature velocity.
        """
        previous = self._previous
        self._previous = (error.copy(), q.copy())
        if previous is None or camera_motion is None:
            return self.estimate
        e_prev, q_prev = previous
        z = (error - e_prev) / self.period - camera_motion @ (q - q_prev) / self.period
        if not self.initialised:
            self.x[:, 0] = z
            self.x[:, 1] = 0.0
            self.p[:] = np.diag([1.0, 1.0])[None] * self.r[:, None, None]
            self.p[:, 1, 1] = self.r / self.period**2
            self.initialised = True
            return self.estimate
        # Predict.
        self.x = self.x @ self.f.T
        self.p = self.f @ self.p @ self.f.T + self.q
        # Update with the scalar measurement of x[0] per coordinate.
        s = self.p[:, 0, 0] + self.r
        gain = self.p[:, :, 0] / s[:, None]
        innovation = z - self.x[:, 0]
        self.x = self.x + gain * innovation[:, None]
        self.p = self.p - gain[:, :, None] * self.p[:, 0:1, :]
        return self.estimate
