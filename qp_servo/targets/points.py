r"""The interaction matrix of an image point (paper eq. 1, erratum 1 corrected), shared
by every kind's point descriptors.

In centred pixels :math:`\bar u = u - c_x`, :math:`\bar v = v - c_y`, for a point at
depth :math:`Z` and a camera twist :math:`(v, \omega)` (optical frame):

.. math::

    L_p = \begin{bmatrix}
      -f/Z & 0 & \bar u/Z & \bar u \bar v/f & -(f^2 + \bar u^2)/f & \bar v \\
      0 & -f/Z & \bar v/Z & (f^2 + \bar v^2)/f & -\bar u \bar v/f & -\bar u
    \end{bmatrix}
"""

from __future__ import annotations

import numpy as np

from ..camera import CameraIntrinsics


def point_interaction_matrix(
    uv: np.ndarray, depth: float | np.ndarray, intrinsics: CameraIntrinsics
) -> np.ndarray:
    r"""Stacked point interaction matrices :math:`L_p` (2n x 6) in pixels.

    Args:
        uv: Pixel coordinates, shape (n, 2) or (2,).
        depth: Depth :math:`Z` of each point in metres, scalar or shape (n,).
        intrinsics: The camera (f, cx, cy).

    Returns:
        :math:`L` such that :math:`\dot{(u,v)} = L (v, \omega)` in px/s for a camera
        twist in m/s and rad/s, optical frame.
    """
    uv = np.atleast_2d(np.asarray(uv, dtype=float))
    f = intrinsics.f
    u = uv[:, 0] - intrinsics.cx
    v = uv[:, 1] - intrinsics.cy
    z = np.broadcast_to(np.asarray(depth, dtype=float), u.shape)
    n = len(u)
    lmat = np.zeros((2 * n, 6))
    lmat[0::2, 0] = -f / z
    lmat[0::2, 2] = u / z
    lmat[0::2, 3] = u * v / f
    lmat[0::2, 4] = -(f * f + u * u) / f
    lmat[0::2, 5] = v
    lmat[1::2, 1] = -f / z
    lmat[1::2, 2] = v / z
    lmat[1::2, 3] = (f * f + v * v) / f
    lmat[1::2, 4] = -u * v / f
    lmat[1::2, 5] = -u
    return lmat


def skew(x: np.ndarray) -> np.ndarray:
    r"""The matrix :math:`[x]_\times` with :math:`[x]_\times y = x \times y`."""
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])
