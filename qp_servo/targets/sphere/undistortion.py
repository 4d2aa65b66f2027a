r"""The sphere's blob seen by a real (distorted) camera, measured in the law's pinhole.

A lens maps the pinhole image of the sphere (an ellipse, :func:`~.geometry.sphere_image`)
onto a curved blob of the real image; the undistortion :math:`U` maps that blob back to
the ellipse. The ellipse's centroid, second moments and area are therefore those of the
*undistorted blob*, which change of variables gives from the real pixels:

.. math::

    \int_{U(\Omega)} g(p_u)\,dp_u = \int_\Omega g(U(p_d))\,\lvert\det \partial U/\partial
    p_d\rvert\,dp_d \approx \sum_{k \in \text{blob}} w_k\, g(U(p_k)), \qquad
    w_k = \lvert\det \partial U/\partial p_d\rvert(p_k),

for :math:`g = 1, p, p p^T`, over the blob's pixel centres :math:`p_k` (qp_servo's
convention). :math:`U(p_k)` is :meth:`~qp_servo.lens.Lens.to_pinhole` and :math:`w_k`
:meth:`~qp_servo.lens.Lens.pinhole_area_scale` (:math:`f^2/(f_x f_y \det J_d)`). This
is the detector's own midpoint-rule estimate (:func:`~.detection.detect_sphere`: a
pixel is the sphere's when its centre is inside the silhouette) carried through the
lens, so it is as exact as the detection on an ideal image: the weights vary smoothly
(by :math:`\sim 3 k_1 r^2` over the image), and their variation within one pixel is
negligible. What remains is the pixelation of the real
image, the same as an ideal camera's, on a grid that is coarser where the lens
compresses the image (barrel distortion). Measured on exact rasters of distorted
sphere silhouettes, 24 spheres of 17-52 px radius all over a 640x480 image at
k1 = -0.25, k2 = 0.08, fovy 60 deg (``tests/test_undistorted_detections.py``): the
undistorted centre is within 0.10 px of the exact pinhole ellipse's (median 0.04), the
semi-axes within 0.12 px (median 0.04), where the same raster without a lens gives
0.07 px and 0.08 px (medians 0.03) and the raw blob is up to 22 px off (median 9).
On a rendered image, the distortion's resampling (``cv2.remap``) adds its own error:
0.35 px at worst (median 0.11) over the image (:mod:`qp_servo.rendering.distorted`).

A truncated blob (cut by the image border) keeps its visible part's moments, and its
ellipse is fitted to the undistorted boundary points off the border, as
:func:`~.detection.detect_sphere` fits the distorted ones.

Cost: Newton's undistortion of every blob pixel (a sphere of 30 px radius has 2800):
``benchmarks/calibration_sim.py`` reports it beside the detection's own time.
"""

from __future__ import annotations

import numpy as np

from ...lens import Lens


def blob_pixel_centres(blob: np.ndarray, x0: int, y0: int) -> np.ndarray:
    """The image positions (n, 2) px of a padded blob mask's pixel centres:
    ``blob[r, c]`` is the pixel whose centre is :math:`(x_0 + c + 0.5, y_0 + r + 0.5)`."""
    rows, cols = np.nonzero(blob)
    return np.column_stack([x0 + cols + 0.5, y0 + rows + 0.5]).astype(np.float64)


def undistorted_moments(pixels: np.ndarray, lens: Lens) -> tuple[float, np.ndarray, np.ndarray]:
    """Area, centroid and covariance of the undistorted blob, in the pinhole's pixels.

    Args:
        pixels: The blob's pixel centres (n, 2) in the real image, px
            (:func:`blob_pixel_centres`).
        lens: The real camera.

    Returns:
        ``(area px², centroid (2,) px, covariance (2, 2) px²)`` of the change of
        variables of the module docstring.
    """
    normalized = lens.normalized(pixels)
    weights = lens.pinhole_area_scale(normalized)
    pinhole = lens.pinhole
    points = pinhole.f * normalized + np.array([pinhole.cx, pinhole.cy])
    area = float(np.sum(weights))
    centroid = weights @ points / area
    centred = points - centroid
    covariance = (centred * weights[:, None]).T @ centred / area
    return area, centroid, 0.5 * (covariance + covariance.T)


def local_affine(lens: Lens, point_px: np.ndarray) -> np.ndarray:
    r"""The Jacobian :math:`\partial p_u / \partial p_d` (2, 2) of the undistortion at a
    real pixel: :math:`f\,J_d^{-1}\,\mathrm{diag}(1/f_x, 1/f_y)`."""
    normalized = lens.normalized(np.asarray(point_px, dtype=np.float64).reshape(1, 2))
    jacobian = lens.distortion_jacobian(normalized)[0]
    return lens.pinhole.f * np.linalg.inv(jacobian) @ np.diag([1.0 / lens.fx, 1.0 / lens.fy])
