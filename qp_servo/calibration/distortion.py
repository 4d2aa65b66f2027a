r"""OpenCV's lens distortion (k1, k2, p1, p2, k3): points both ways, and distorting an
ideal pinhole render into what the lens would show.

The model maps *ideal* normalised coordinates :math:`(x, y) = (X/Z, Y/Z)` (optical
frame) to *distorted* ones, with :math:`r^2 = x^2 + y^2`:

.. math::

    x_d &= x\,(1 + k_1 r^2 + k_2 r^4 + k_3 r^6) + 2 p_1 x y + p_2 (r^2 + 2 x^2) \\
    y_d &= y\,(1 + k_1 r^2 + k_2 r^4 + k_3 r^6) + p_1 (r^2 + 2 y^2) + 2 p_2 x y

and pixels are :math:`u = f_x x_d + c_x`, :math:`v = f_y y_d + c_y`; the ideal pixel of
the same ray is :math:`f_x x + c_x`. Distorting is closed-form (``cv2.projectPoints``);
undistorting is iterative (``cv2.undistortPoints``), run here to convergence
(:data:`UNDISTORT_CRITERIA`) rather than OpenCV's default of exactly 5 iterations, which
leaves 0.01 px at the corners of a 640x480 image with :math:`k_1 = -0.25`.

Every pixel coordinate here is in **OpenCV's convention** (pixel centres at integers).

**Distorting an image.** For each pixel :math:`u_d` of the distorted output, the
colour is the ideal image's at the ideal position of the same ray,
:math:`K_s\,\mathrm{undistort}(K^{-1} u_d)`, sampled by ``cv2.remap``
(:func:`distortion_maps`). ``cv2.initUndistortRectifyMap`` computes the *other*
direction (for each ideal pixel, where the lens puts it) and is the tool to undistort
a camera image, not to make one. With barrel distortion (:math:`k_1 < 0`) the ideal
positions of the output's border pixels lie *outside* the image of the same ``K``:
render the ideal image with the wider camera of :func:`ideal_render_camera` (same
focal lengths, more pixels around) so no part of the output is left black.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from .camera_matrix import check_camera_matrix, check_distortion, check_image_size
from .errors import CalibrationError

#: Termination of ``cv2.undistortPoints``: at most 50 iterations, stop when the
#: re-distorted point is within 1e-8 px of the input (reached in under 20 iterations
#: for :math:`|k_1| \le 0.3` over a 640x480 image).
UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-8)


def _points(points: np.ndarray) -> np.ndarray:
    array = np.asarray(points, dtype=np.float64)
    if array.ndim == 0 or array.shape[-1] != 2:
        raise CalibrationError(f"image points must have shape (..., 2), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise CalibrationError("image points have non-finite entries")
    return array


def distort_points(points_px: np.ndarray, K: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """Where the lens puts ideal pinhole pixels.

    Args:
        points_px: (..., 2) ideal (undistorted) pixel positions, px, OpenCV's convention.
        K: 3x3 camera matrix, px, OpenCV's convention.
        dist: (5,) ``(k1, k2, p1, p2, k3)``.

    Returns:
        (..., 2) the distorted pixel positions, px, OpenCV's convention.
    """
    points = _points(points_px)
    K = check_camera_matrix(K)
    dist = check_distortion(dist)
    flat = points.reshape(-1, 2)
    if flat.shape[0] == 0:
        return points.copy()
    rays = np.column_stack(
        [(flat[:, 0] - K[0, 2]) / K[0, 0], (flat[:, 1] - K[1, 2]) / K[1, 1], np.ones(len(flat))]
    )
    image, _ = cv2.projectPoints(rays.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K, dist)
    return image.reshape(points.shape)


def undistort_points(points_px: np.ndarray, K: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """The ideal pinhole pixels of distorted image points (``cv2.undistortPoints`` with
    ``P = K``, iterated to :data:`UNDISTORT_CRITERIA`).

    Args:
        points_px: (..., 2) pixel positions in the camera's (distorted) image, px,
            OpenCV's convention.
        K: 3x3 camera matrix, px, OpenCV's convention.
        dist: (5,) ``(k1, k2, p1, p2, k3)``.

    Returns:
        (..., 2) where an ideal pinhole camera with the same ``K`` would see the same
        rays, px, OpenCV's convention.
    """
    points = _points(points_px)
    K = check_camera_matrix(K)
    dist = check_distortion(dist)
    flat = points.reshape(-1, 1, 2)
    if flat.shape[0] == 0:
        return points.copy()
    ideal = cv2.undistortPoints(flat, K, dist, P=K, criteria=UNDISTORT_CRITERIA)
    return ideal.reshape(points.shape)


@dataclass(frozen=True)
class DistortionMaps:
    """The ``cv2.remap`` maps that turn an ideal render into the distorted image.

    Attributes:
        map_x: (H, W) float32, for each output pixel, the source column (OpenCV's
            convention) in the ideal image.
        map_y: (H, W) float32, the source row.
        source_size: ``(width, height)`` the ideal image must have, px.
    """

    map_x: np.ndarray
    map_y: np.ndarray
    source_size: tuple[int, int]

    @property
    def size(self) -> tuple[int, int]:
        """``(width, height)`` of the distorted output, px."""
        return self.map_x.shape[1], self.map_x.shape[0]


def distortion_maps(
    K: np.ndarray,
    dist: np.ndarray,
    size: tuple[int, int],
    source_K: np.ndarray | None = None,
    source_size: tuple[int, int] | None = None,
) -> DistortionMaps:
    r"""For each pixel of the distorted output image, its source in the ideal one.

    .. math::

        \mathrm{map}(u_d) = K_s \,\mathrm{undistort}\big(K^{-1} u_d;\ k_1 \dots k_3\big)

    computed with ``cv2.undistortPoints`` (``P = source_K``) over the whole pixel grid
    (~0.1 s for 640x480; compute once per camera and reuse with
    :func:`apply_distortion_maps`).

    Args:
        K: 3x3 camera matrix of the distorted camera, px, OpenCV's convention.
        dist: (5,) its distortion ``(k1, k2, p1, p2, k3)``.
        size: ``(width, height)`` of the distorted output, px.
        source_K: camera matrix of the ideal render (OpenCV's convention); default
            ``K``. Use :func:`ideal_render_camera` to get one that covers the output.
        source_size: ``(width, height)`` of the ideal render; default ``size``.

    Returns:
        The maps.
    """
    K = check_camera_matrix(K)
    dist = check_distortion(dist)
    width, height = check_image_size(size, "size")
    source_K = K if source_K is None else check_camera_matrix(source_K, "source_K")
    source_size = (width, height) if source_size is None else check_image_size(source_size)
    u, v = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
    grid = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
    ideal = cv2.undistortPoints(grid, K, dist, P=source_K, criteria=UNDISTORT_CRITERIA)
    ideal = ideal.reshape(height, width, 2).astype(np.float32)
    return DistortionMaps(
        map_x=np.ascontiguousarray(ideal[..., 0]),
        map_y=np.ascontiguousarray(ideal[..., 1]),
        source_size=source_size,
    )


def apply_distortion_maps(
    image: np.ndarray,
    maps: DistortionMaps,
    interpolation: int = cv2.INTER_LINEAR,
    border_value: float = 0.0,
) -> np.ndarray:
    """The distorted image: ``cv2.remap`` of the ideal render by ``maps``.

    Output pixels whose source falls outside the ideal image get ``border_value``
    (default black). Bilinear
    ``cv2.remap`` interpolates at 1/32 px steps (OpenCV's ``INTER_BITS``), a position
    error of at most 1/64 px.

    Raises:
        CalibrationError: ``image`` is not of ``maps.source_size``.
    """
    image = np.asarray(image)
    if (image.ndim not in (2, 3)) or (image.shape[1], image.shape[0]) != maps.source_size:
        raise CalibrationError(
            f"the ideal image must be {maps.source_size[0]}x{maps.source_size[1]}, "
            f"got shape {image.shape}"
        )
    return cv2.remap(
        image,
        maps.map_x,
        maps.map_y,
        interpolation,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=border_value,
    )


def distort_image(
    image: np.ndarray,
    K: np.ndarray,
    dist: np.ndarray,
    size: tuple[int, int] | None = None,
    source_K: np.ndarray | None = None,
) -> np.ndarray:
    """The image a lens with ``dist`` would give, from an ideal pinhole render.

    Args:
        image: The ideal render (any dtype and channel count ``cv2.remap`` takes),
            made with ``source_K`` (default ``K``).
        K: 3x3 camera matrix of the distorted camera, px, OpenCV's convention.
        dist: (5,) ``(k1, k2, p1, p2, k3)``.
        size: ``(width, height)`` of the output, px; default the render's size.
        source_K: camera matrix of the render, OpenCV's convention; default ``K``.

    Returns:
        The distorted image, ``size``, same dtype and channels as ``image``.
    """
    source_size = (np.asarray(image).shape[1], np.asarray(image).shape[0])
    size = source_size if size is None else size
    return apply_distortion_maps(image, distortion_maps(K, dist, size, source_K, source_size))


def ideal_render_camera(
    K: np.ndarray, dist: np.ndarray, size: tuple[int, int], border_px: int = 2
) -> tuple[np.ndarray, tuple[int, int]]:
    """The ideal camera whose render covers every source pixel of the distorted image.

    The ideal positions of the output's border pixels (:func:`undistort_points`) give
    the extent; the render keeps ``K``'s focal lengths and adds whole pixels on each
    side (plus ``border_px`` for bilinear interpolation), shifting the principal point
    by the left and top margins. For barrel distortion the render is larger than the
    output; with no distortion it is ``K`` and ``size`` plus the border.

    Args:
        K: 3x3 camera matrix of the distorted camera, px, OpenCV's convention.
        dist: (5,) ``(k1, k2, p1, p2, k3)``.
        size: ``(width, height)`` of the distorted output, px.
        border_px: Extra pixels on each side, >= 0.

    Returns:
        ``(source_K, source_size)``: the render's camera matrix (OpenCV's convention)
        and ``(width, height)``, px.
    """
    K = check_camera_matrix(K)
    width, height = check_image_size(size, "size")
    if border_px < 0:
        raise CalibrationError(f"border_px must be >= 0, got {border_px}")
    us, vs = np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64)
    edge = np.concatenate(
        [
            np.column_stack([us, np.zeros(width)]),
            np.column_stack([us, np.full(width, height - 1.0)]),
            np.column_stack([np.zeros(height), vs]),
            np.column_stack([np.full(height, width - 1.0), vs]),
        ]
    )
    ideal = undistort_points(edge, K, dist)
    low = np.minimum(ideal.min(axis=0), 0.0)
    high = np.maximum(ideal.max(axis=0), [width - 1.0, height - 1.0])
    left, top = (math.ceil(-x) + border_px for x in low)
    right = math.ceil(high[0] - (width - 1)) + border_px
    bottom = math.ceil(high[1] - (height - 1)) + border_px
    source_K = K.copy()
    source_K[0, 2] += left
    source_K[1, 2] += top
    return source_K, (width + left + right, height + top + bottom)
