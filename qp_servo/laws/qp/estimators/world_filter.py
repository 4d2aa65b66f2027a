r"""The target's motion estimated in the world frame (the design notes' estimator).

The camera's pose is known exactly from the joint encoders; only the target moves
unknown. The image-space filter (:mod:`.image_filter`) filters the features, which mixes
the two: smoothing the noise also lags the arm's own motion. Here the target's position
is recovered from each frame and the camera pose at that frame,

.. math::

    P_w = {}^wR_c\, P_c + {}^wp_c, \qquad P_c = R\,s \ \text{(the sphere centre)},

and filtered by a constant-velocity Kalman filter in the world frame, state
:math:`x = (P_w, V_w)` (m, m/s):

.. math::

    x_{k+1} = \begin{bmatrix} I & \Delta t I \\ 0 & I \end{bmatrix} x_k + w_k, \quad
    Q = q_a \begin{bmatrix} \Delta t^3/3\, I & \Delta t^2/2\, I \\
        \Delta t^2/2\, I & \Delta t\, I \end{bmatrix}, \quad
    z_k = P_w + n_k, \quad \mathrm{cov}(n_k) = {}^wR_c\, \Sigma_c\, {}^wR_c^T .

:math:`q_a` (m²/s³) is the spectral density of the target's white acceleration; with
``order=2`` the state also holds the acceleration, driven by white jerk (a circle's
acceleration turns with it: a constant-velocity model lags it).
:math:`\Sigma_c` follows from the assumed pixel noise :math:`\sigma` on the ellipse's
centre and semi-axes: laterally :math:`\sigma Z / f` (m), in depth
:math:`\sigma_r Z^2/(f R)` with :math:`\sigma_r = \sigma/\sqrt 2` for the equal-area
radius :math:`\sqrt{ab}`. The law then uses the filtered target, predicted to now and
seen from the *current* camera pose, as its features, and the target's filtered
velocity as the feed-forward: ego-motion carries no filter lag, so the noise can be
filtered harder.

A filter tuned for smooth motion believes a jump only slowly, and its velocity (and
acceleration) state winds up meanwhile: the arm overshoots the new position and swings
back. The innovation gate catches that: a measurement whose normalised innovation
squared :math:`d^2 = \nu^T S^{-1} \nu`, :math:`\nu = z_k - \hat P_w`,
:math:`S = P_{PP} + \mathrm{cov}(n_k)`, exceeds ``jump_gate`` (chi-square with 3
degrees of freedom: 1e-6 of the draws of a consistent filter exceed 30.7)
restarts the filter at that measurement.
"""

from __future__ import annotations

import math

import numpy as np

try:  # np.linalg.inv's own kernel (LAPACK gesv against I), without its Python wrapper.
    from numpy.linalg import _umath_linalg

    def _inverse(a: np.ndarray) -> np.ndarray:
        return _umath_linalg.inv(a, signature="d->d")

except ImportError:  # pragma: no cover - a numpy without the private module.
    _inverse = np.linalg.inv


class WorldTargetFilter:
    """Kalman filter of a target point in the world frame, constant velocity
    (``order`` 1) or constant acceleration (``order`` 2).

    The QP law builds it from its settings (:class:`~qp_servo.laws.qp.settings.QPSettings`:
    ``target_noise_psd``, ``target_model``, ``target_jump_gate``), which hold the
    defaults.

    Args:
        noise_psd: :math:`q`, the density of the white noise driving the highest
            derivative: acceleration (m²/s³) for order 1, jerk (m²/s⁵) for order 2.
        order: 1 (state P, V) or 2 (state P, V, A).
        initial_speed: Standard deviation of the velocity at initialisation, m/s (and of
            the acceleration, in m/s², for order 2).
        jump_gate: Restart at a measurement whose normalised innovation squared exceeds
            this (None: never). :attr:`nis` holds the last value, :attr:`jumps` the
            number of restarts.
    """

    def __init__(
        self,
        noise_psd: float,
        order: int,
        initial_speed: float = 0.5,
        *,
        jump_gate: float | None,
    ):
        if not noise_psd > 0.0:
            raise ValueError(f"noise_psd must be positive, got {noise_psd}")
        if order not in (1, 2):
            raise ValueError(f"order must be 1 or 2, got {order}")
        if jump_gate is not None and not jump_gate > 0.0:
            raise ValueError(f"jump_gate must be positive or None, got {jump_gate}")
        self.noise_psd = float(noise_psd)
        self.order = int(order)
        self.initial_speed = float(initial_speed)
        self.jump_gate = None if jump_gate is None else float(jump_gate)
        self.jumps = 0
        # (dt, F, Q, F^T) of the last period seen.
        self._cached: tuple[float, np.ndarray, np.ndarray, np.ndarray] | None = None
        self.reset()

    def reset(self) -> None:
        """Forget the estimate (e.g. after the target was lost)."""
        self.x: np.ndarray | None = None
        self.p = np.zeros((3 * (self.order + 1),) * 2)
        self.time_s = 0.0
        self.nis = 0.0

    def _transition(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """F, Q and F^T of the discretised model: Q_ij = q dt^(2n+1-i-j) / ((n-i)!(n-j)!
        (2n+1-i-j)) for the n-th order integrator chain (per axis, times I_3)."""
        dt = round(dt, 9)  # k T - (k - 1) T differs in its last bits from step to step.
        if self._cached is not None and self._cached[0] == dt:
            return self._cached[1:]  # The loop's period: every step.
        n = self.order
        i3 = np.eye(3)
        f = np.eye(3 * (n + 1))
        for k in range(1, n + 1):
            for r in range(n + 1 - k):
                f[3 * r : 3 * r + 3, 3 * (r + k) : 3 * (r + k) + 3] = dt**k / math.factorial(k) * i3
        q = np.zeros_like(f)
        for r in range(n + 1):
            for c in range(n + 1):
                power = 2 * n + 1 - r - c
                scale = math.factorial(n - r) * math.factorial(n - c) * power
                q[3 * r : 3 * r + 3, 3 * c : 3 * c + 3] = dt**power / scale * i3
        q *= self.noise_psd
        self._cached = (dt, f, q, f.T)
        return f, q, f.T

    def update(self, point: np.ndarray, covariance: np.ndarray, time_s: float) -> None:
        """Fold in a measurement of the point (world, m) with its covariance (3, 3)."""
        point = np.asarray(point, dtype=float)
        if self.x is None:
            self.x = np.concatenate([point, np.zeros(3 * self.order)])
            self.p = np.zeros_like(self.p)
            self.p[:3, :3] = covariance
            for k in range(1, self.order + 1):
                self.p[3 * k : 3 * k + 3, 3 * k : 3 * k + 3] = self.initial_speed**2 * np.eye(3)
            self.time_s = float(time_s)
            return
        f, q, f_t = self._transition(max(float(time_s) - self.time_s, 0.0))
        # The products as ndarray.dot: the same BLAS calls as @, without the ufunc set-up.
        x = f.dot(self.x)
        p = f.dot(self.p).dot(f_t) + q
        s_inv = _inverse(p[:3, :3] + covariance)  # S^-1 (3 x 3), for NIS and K.
        innovation = point - x[:3]
        self.nis = float(innovation.dot(s_inv).dot(innovation))
        if self.jump_gate is not None and self.nis > self.jump_gate:
            self.jumps += 1
            self.x = None
            self.update(point, covariance, time_s)
            return
        gain = p[:, :3].dot(s_inv)  # K = P H^T S^-1, H = [I 0 ...].
        self.x = x + gain.dot(innovation)
        self.p = p - gain.dot(p[:3, :])
        self.p = 0.5 * (self.p + self.p.T)
        self.time_s = float(time_s)

    def predict(self, time_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Position (m) and velocity (m/s) in the world frame predicted at ``time_s``."""
        assert self.x is not None, "update() first"
        dt = float(time_s) - self.time_s
        if dt == 0.0:  # At the last update (no latency): the state itself.
            return self.x[:3].copy(), self.x[3:6].copy()
        position, velocity = self.x[:3] + dt * self.x[3:6], self.x[3:6].copy()
        if self.order == 2:
            position += 0.5 * dt * dt * self.x[6:9]
            velocity += dt * self.x[6:9]
        return position, velocity
