r"""The camera matrix :math:`K`, the distortion vector, and the two pixel conventions.

Two conventions place the pixel grid differently:

- **OpenCV's** (every function of :mod:`qp_servo.calibration`, every ``K`` it takes or
  returns, unless a name says ``qp_servo``): pixel ``(row i, col j)`` has its centre at
  :math:`(u, v) = (j, i)`; the image spans :math:`[-0.5, W - 0.5]`.
- **qp_servo's** (the project's camera model and detectors, and the intrinsics
  JSON file of :mod:`qp_servo.calibration.files`): the origin is the top-left *corner*
  of the top-left pixel, so the same centre is at :math:`(j + 0.5, i + 0.5)`; the image
  spans :math:`[0, W]`.

Both have :math:`u` right and :math:`v` down; a point's coordinates differ by
:data:`PIXEL_CENTRE_OFFSET`: :math:`u_{qp} = u_{cv} + 0.5`, :math:`v_{qp} = v_{cv} + 0.5`,
and so do the principal points: :math:`c_{x,qp} = c_{x,cv} + 0.5`. Focal lengths and
distortion coefficients are the same in both.

.. math::

    K = \begin{bmatrix} f_x & 0 & c_x \\ 0 & f_y & c_y \\ 0 & 0 & 1 \end{bmatrix}
    \quad\text{(px; zero skew)}
"""

from __future__ import annotations

import numpy as np

from .errors import CalibrationError

#: qp_servo's coordinate of a point minus OpenCV's, px, on both axes.
PIXEL_CENTRE_OFFSET = 0.5


def to_qp_servo_pixels(points_cv: np.ndarray) -> np.ndarray:
    """Image points (..., 2) from OpenCV's convention (integer centres) to qp_servo's
    (corner origin): ``+ 0.5`` px."""
    return np.asarray(points_cv, dtype=np.float64) + PIXEL_CENTRE_OFFSET


def to_opencv_pixels(points_qp: np.ndarray) -> np.ndarray:
    """Image points (..., 2) from qp_servo's convention (corner origin) to OpenCV's
    (integer centres): ``- 0.5`` px."""
    return np.asarray(points_qp, dtype=np.float64) - PIXEL_CENTRE_OFFSET


def to_qp_servo_principal_point(cx_cv: float, cy_cv: float) -> tuple[float, float]:
    """The principal point ``(cx, cy)`` in px from OpenCV's convention to qp_servo's:
    :math:`c_{qp} = c_{cv} + 0.5`."""
    return float(cx_cv) + PIXEL_CENTRE_OFFSET, float(cy_cv) + PIXEL_CENTRE_OFFSET


def to_opencv_principal_point(cx_qp: float, cy_qp: float) -> tuple[float, float]:
    """The principal point ``(cx, cy)`` in px from qp_servo's convention to OpenCV's:
    :math:`c_{cv} = c_{qp} - 0.5`."""
    return float(cx_qp) - PIXEL_CENTRE_OFFSET, float(cy_qp) - PIXEL_CENTRE_OFFSET


def camera_matrix(fx: float, fy: float, cx: float, cy: float) -> np.ndarray:
    """The 3x3 ``K`` of focal lengths and a principal point, px (in whichever convention
    ``cx, cy`` are given)."""
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]], dtype=np.float64)


def to_qp_servo_camera_matrix(K_cv: np.ndarray) -> np.ndarray:
    """``K`` with its principal point moved from OpenCV's convention to qp_servo's."""
    K = check_camera_matrix(K_cv).copy()
    K[0, 2], K[1, 2] = to_qp_servo_principal_point(K[0, 2], K[1, 2])
    return K


def to_opencv_camera_matrix(K_qp: np.ndarray) -> np.ndarray:
    """``K`` with its principal point moved from qp_servo's convention to OpenCV's."""
    K = check_camera_matrix(K_qp).copy()
    K[0, 2], K[1, 2] = to_opencv_principal_point(K[0, 2], K[1, 2])
    return K


def check_camera_matrix(K: object, name: str = "K") -> np.ndarray:
    """``K`` as a float64 3x3 camera matrix, or :class:`CalibrationError`: finite, zero
    skew, positive focal lengths, last row ``[0, 0, 1]``."""
    matrix = np.asarray(K, dtype=np.float64)
    if matrix.shape != (3, 3):
        raise CalibrationError(f"{name} must be a 3x3 camera matrix, got shape {matrix.shape}")
    if not np.all(np.isfinite(matrix)):
        raise CalibrationError(f"{name} has non-finite entries")
    if matrix[0, 0] <= 0.0 or matrix[1, 1] <= 0.0:
        raise CalibrationError(
            f"{name} must have positive focal lengths, got fx={matrix[0, 0]}, fy={matrix[1, 1]}"
        )
    if matrix[0, 1] != 0.0 or matrix[1, 0] != 0.0 or not np.array_equal(matrix[2], [0, 0, 1]):
        raise CalibrationError(f"{name} must be [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]")
    return matrix


def check_distortion(dist: object, name: str = "distortion") -> np.ndarray:
    """``dist`` as float64 ``(k1, k2, p1, p2, k3)``, or :class:`CalibrationError`.

    ``None`` means no distortion; 4 coefficients get ``k3 = 0``. OpenCV's longer
    models (8, 12 or 14 coefficients) are accepted only if the terms past ``k3`` are
    zero: this package models the 5-coefficient lens.
    """
    if dist is None:
        return np.zeros(5)
    vector = np.asarray(dist, dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(vector)):
        raise CalibrationError(f"{name} has non-finite entries")
    if vector.size == 4:
        vector = np.append(vector, 0.0)
    if vector.size not in (5, 8, 12, 14):
        raise CalibrationError(
            f"{name} must hold 4 or 5 coefficients (k1, k2, p1, p2[, k3]), got {vector.size}"
        )
    if np.any(vector[5:] != 0.0):
        raise CalibrationError(
            f"{name} uses OpenCV's rational, thin-prism or tilted terms "
            f"({vector.size} coefficients): only (k1, k2, p1, p2, k3) is supported"
        )
    return vector[:5].copy()


def check_image_size(size: object, name: str = "image_size") -> tuple[int, int]:
    """``size`` as ``(width, height)`` in px, both positive integers, or
    :class:`CalibrationError`."""
    try:
        width, height = (int(s) for s in size)  # type: ignore[union-attr]
        exact = all(float(s) == int(s) for s in size)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise CalibrationError(f"{name} must be (width, height) in px, got {size!r}") from None
    if not exact or width <= 0 or height <= 0:
        raise CalibrationError(f"{name} must be two positive integers (px), got {size!r}")
    return width, height
