r"""Damping and smoothness on the camera twist, in pixels of image motion.

The joint-space damping and smoothness (``mink.DampingTask``,
:class:`~.smoothness_task.SmoothnessTask`) weigh joint radians: the same weight means
one thing on the Puma's 0.5 m links, another on the Panda's, and something else
again on the free camera, whose "joints" are metres and radians of camera motion.
This task weighs the camera's own motion instead, :math:`\xi\,T = J_c(q)\,\Delta q`
(optical frame), in the pixels that motion moves the image by:

.. math::

    r = \sqrt{w}\; \Omega \, J_c(q) \, (\Delta q - T \dot q_{ref}), \qquad
    \Omega = f \operatorname{diag}(1/Z^*, 1/Z^*, 1/Z^*, 1, 1, 1),

with :math:`f` the focal length (px) and :math:`Z^*` the desired depth (m):
:math:`f v T / Z^*` px is how far a translation :math:`vT` moves the image of a
point at the goal depth, :math:`f \omega T` px how far a rotation :math:`\omega T`
moves the image centre. :math:`\dot q_{ref} = 0` gives a damping on the twist,
:math:`\dot q_{ref} = \dot q_{prev}` a smoothness on its change. Both weights are
then dimensionless ratios to the feature task's pixels, and a robot whose
:math:`J_c` is invertible sees exactly the same QP in :math:`\xi` as the free camera
(:math:`J_c = I`): one preset, one behaviour. Motion in the null space of
:math:`J_c` (a redundant arm) is not weighed here; a small joint damping takes it.
"""

from __future__ import annotations

import mink
import numpy as np

from ....camera import CameraIntrinsics


def twist_pixel_weights(intrinsics: CameraIntrinsics, desired_depth: float) -> np.ndarray:
    r""":math:`\Omega`'s diagonal (6,): px of image motion per m (the three translations)
    and per rad (the three rotations) of camera motion, :math:`f/Z^*` and :math:`f`."""
    f = float(intrinsics.f)
    z = float(desired_depth)
    return np.array([f / z, f / z, f / z, f, f, f])


class TwistTask(mink.Task):
    r"""Penalise the camera twist (``smooth=False``) or its change (``smooth=True``).

    Args:
        nv: Dofs of the law's model.
        weight: :math:`\sqrt{w}` (dimensionless: px of residual per px of image motion).
        pixel_weights: :math:`\Omega`'s diagonal (6,), :func:`twist_pixel_weights`.
        period: Control period T in s.
        smooth: Whether the reference is the previous command (smoothness) or rest
            (damping).

    The law sets :attr:`camera_jacobian` (:math:`J_c`, 6 x nv) every step and, for a
    smoothness, :attr:`previous` (:math:`\dot q_{prev}`, nv).
    """

    def __init__(
        self, nv: int, weight: float, pixel_weights: np.ndarray, period: float, smooth: bool
    ) -> None:
        if weight < 0.0:
            raise mink.InvalidGain("twist task weight must be >= 0")
        super().__init__(cost=np.full(6, float(weight)), gain=1.0)
        self.scale = float(weight) * np.asarray(pixel_weights, dtype=float)
        self.period = float(period)
        self.smooth = bool(smooth)
        self.camera_jacobian = np.zeros((6, nv))
        self.previous = np.zeros(nv)

    def compute_error(self, configuration: mink.Configuration) -> np.ndarray:
        if not self.smooth:
            return np.zeros(6)
        return -self.period * (self.camera_jacobian @ self.previous)

    def compute_jacobian(self, configuration: mink.Configuration) -> np.ndarray:
        return self.camera_jacobian

    def compute_qp_residual(self, configuration: mink.Configuration):
        weighted = self.scale[:, None] * self.camera_jacobian
        if not self.smooth:
            return weighted, np.zeros(6), 0.0
        return weighted, self.period * (weighted @ self.previous), 0.0


def twist_feature_weights(desired_interaction: np.ndarray, pixel_weights: np.ndarray) -> np.ndarray:
    r"""Feature weights (k,) in px per feature unit, the same on every robot: the
    inverse of each row's norm in the twist metric,
    :math:`W_i = 1 / \|L^*_i \Omega^{-1}\|`, with :math:`L^*` the interaction matrix at
    the goal. A unit of feature :math:`i` then weighs what the image motion (px) of the
    smallest camera motion that changes it by one unit weighs: a pixel of image error
    about a pixel (:math:`1/\sqrt 2` for a point, whose pixel a translation and a
    rotation both move), a radian of :math:`\theta u` :math:`f` px, a unit of
    :math:`\log Z` :math:`f` px. Near the goal every feature direction then has about
    the same gain against the twist damping, the tilts that barely move the corners
    included (the ``pixel`` weights give those a few px per rad, which any damping
    then stalls).

    Raises:
        ValueError: A row of :math:`L^*` that no camera motion changes (weight infinite).
    """
    rows = np.asarray(desired_interaction, dtype=float) / np.asarray(pixel_weights)[None, :]
    norms = np.linalg.norm(rows, axis=1)
    if np.any(norms <= 0.0):
        raise ValueError("a feature that no camera motion changes has no twist weight")
    return 1.0 / norms
