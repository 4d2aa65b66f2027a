r"""Visibility: keep the sphere's silhouette inside the image, minus a margin.

The four extreme points of the blob, :math:`p_i = c \pm r e_u`, :math:`c \pm r e_v`
(centre :math:`c`, apparent radius :math:`r`), move as
:math:`\dot p_i = L_{p_i} J_c \dot q` (point interaction matrix at the centre's depth).
Linearised over one step, like mink's configuration limit, each may approach the
border :math:`b` at most at a fraction ``gain`` of its distance per step:

.. math::

    \pm L_{p_i} J_c \Delta q \le \gamma\, d_i, \qquad d_i = \text{distance of } p_i
    \text{ to the margin line (px)}.

A point already past the margin (:math:`d_i < 0`) must not move further out
(:math:`d_i` is clipped at 0), which keeps the limit feasible: :math:`\Delta q = 0`
always satisfies it. The QP law drops the limit for a step if the problem is still
infeasible (status ``relaxed``).
"""

from __future__ import annotations

import mink
import numpy as np

from ..camera import EYE_OPTICAL_SITE, CameraIntrinsics


class VisibilityLimit(mink.Limit):
    """Keep the silhouette's extreme points ``margin_px`` inside the image border.

    Args:
        intrinsics: The eye camera.
        margin_px: Margin in pixels from each border.
        gain: :math:`\\gamma` in (0, 1]: fraction of the distance to the margin that
            may be covered in one step.
    """

    def __init__(
        self,
        intrinsics: CameraIntrinsics,
        margin_px: float = 20.0,
        gain: float = 0.5,
        site: str = EYE_OPTICAL_SITE,
    ) -> None:
        if not 0.0 < gain <= 1.0:
            raise mink.LimitDefinitionError("visibility gain must be in (0, 1]")
        if margin_px < 0.0:
            raise mink.LimitDefinitionError("visibility margin must be >= 0")
        self.intrinsics = intrinsics
        self.margin = float(margin_px)
        self.gain = float(gain)
        self.site = site
        self.center: np.ndarray | None = None
        self.radius = 0.0
        self.depth = 1.0
        self.camera_jacobian: np.ndarray | None = None

    def set_blob(
        self,
        center: np.ndarray,
        radius: float,
        depth: float,
        camera_jacobian: np.ndarray | None = None,
    ) -> None:
        """This step's blob: centre (px), apparent radius (px), centre depth (m), and
        the camera Jacobian J_c at this step's q if the caller has it (6 x nv)."""
        self.center, self.radius, self.depth = np.asarray(center, float), float(radius), depth
        self.camera_jacobian = camera_jacobian

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float):
        if self.center is None:
            return mink.Constraint()
        k, r, m, z = self.intrinsics, self.radius, self.margin, self.depth
        f = k.f
        u, v = self.center[0] - k.cx, self.center[1] - k.cy  # Centred pixels.
        # Only the u row of the left/right points and the v row of the top/bottom ones
        # matter (rows of the point interaction matrix, qp_servo.features).
        rows = np.empty((4, 6))
        for i, uu in enumerate((u - r, u + r)):
            rows[i] = (-f / z, 0.0, uu / z, uu * v / f, -(f * f + uu * uu) / f, v)
        for i, vv in enumerate((v - r, v + r)):
            rows[2 + i] = (0.0, -f / z, vv / z, (f * f + vv * vv) / f, -u * vv / f, -u)
        jac = self.camera_jacobian
        if jac is None:
            jac = configuration.get_frame_jacobian(self.site, "site")
        g = (rows @ jac) * np.array([-1.0, 1.0, -1.0, 1.0])[:, None]
        c = self.center
        distance = np.array(
            [c[0] - r - m, k.width - m - (c[0] + r), c[1] - r - m, k.height - m - (c[1] + r)]
        )
        return mink.Constraint(G=g, h=self.gain * np.maximum(distance, 0.0))
