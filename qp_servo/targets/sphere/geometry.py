r"""The exact image of a sphere seen by the pinhole camera, and its inverse.

The image of a sphere of radius :math:`R` centred at :math:`P_0` (optical frame) is the
ellipse cut from the image plane by the cone of rays tangent to it. A ray :math:`r` is
on that cone iff :math:`(P_0 \cdot r)^2 = (\|P_0\|^2 - R^2)\|r\|^2`, i.e.
:math:`r^T A r = 0` with :math:`A = \beta I - P_0 P_0^T`, :math:`\beta = \|P_0\|^2 - R^2`
(negative inside the silhouette). :func:`sphere_image` computes that ellipse and
:func:`sphere_from_ellipse` inverts it exactly; :func:`sphere_centre_covariance` is the
noise of the recovered centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...camera import CameraIntrinsics
from ...exceptions import GeometryError


@dataclass(frozen=True)
class Ellipse:
    r"""An image ellipse :math:`\{u : (u - c)^T S (u - c) \le 1\}`, in pixels.

    Attributes:
        center: Centre :math:`c = (u, v)` in pixels.
        shape: The 2x2 symmetric positive-definite matrix :math:`S` in 1/px².
    """

    center: np.ndarray
    shape: np.ndarray

    @classmethod
    def from_moments(cls, centroid: np.ndarray, covariance: np.ndarray) -> Ellipse:
        r"""The filled ellipse with the given centroid and second central moments.

        A uniform ellipse with matrix :math:`S` has covariance
        :math:`\Sigma = S^{-1}/4`, so :math:`S = \Sigma^{-1}/4`.
        """
        cov = np.asarray(covariance, dtype=float)
        if np.linalg.det(cov) <= 0.0:
            raise GeometryError("degenerate ellipse: covariance is not positive definite")
        return cls(np.asarray(centroid, dtype=float), np.linalg.inv(cov) / 4.0)

    @property
    def semi_axes(self) -> tuple[float, float]:
        """Semi-axes (major, minor) in pixels."""
        eig = np.linalg.eigvalsh(self.shape)  # Ascending: the major axis first.
        return float(1.0 / np.sqrt(eig[0])), float(1.0 / np.sqrt(eig[1]))

    @property
    def radius(self) -> float:
        r"""Equal-area radius :math:`\sqrt{ab}` in pixels."""
        a, b = self.semi_axes
        return float(np.sqrt(a * b))

    @property
    def area(self) -> float:
        a, b = self.semi_axes
        return float(np.pi * a * b)

    def point_at(self, angle: float | np.ndarray) -> np.ndarray:
        r"""Boundary point(s) on the ray from the centre at image angle ``angle`` (rad).

        The angle is counter-clockwise as seen in the image: direction
        :math:`(\cos\theta, -\sin\theta)` in (u, v), so :math:`\pi/2` is straight up.
        Returns shape (2,) for a scalar angle, (n, 2) for n angles.
        """
        theta = np.atleast_1d(np.asarray(angle, dtype=float))
        dirs = np.stack([np.cos(theta), -np.sin(theta)], axis=-1)
        t = 1.0 / np.sqrt(np.einsum("ni,ij,nj->n", dirs, self.shape, dirs))
        points = self.center + t[:, None] * dirs
        return points[0] if np.ndim(angle) == 0 else points

    def conic(self) -> np.ndarray:
        r"""The 3x3 conic :math:`C` with :math:`m^T C m = 0` on the boundary,
        negative inside, for homogeneous pixels :math:`m = (u, v, 1)`."""
        s, c = self.shape, self.center
        conic = np.empty((3, 3))
        conic[:2, :2] = s
        conic[:2, 2] = conic[2, :2] = -s @ c
        conic[2, 2] = c @ s @ c - 1.0
        return conic


def sphere_image(center: np.ndarray, radius: float, intrinsics: CameraIntrinsics) -> Ellipse:
    r"""The exact image (an ellipse) of a sphere seen by the pinhole camera.

    The tangent cone :math:`r^T A r = 0`, :math:`A = \beta I - P_0 P_0^T`, becomes the
    pixel conic :math:`C = K^{-T} A K^{-1}`; its centre is :math:`-C_{2\times2}^{-1} b`
    and its shape matrix :math:`-C_{2\times2}/k`, with :math:`k` the conic's value at
    the centre. The centre is *not* the projection of :math:`P_0` (off-axis spheres
    image as ellipses elongated away from the principal point).

    Args:
        center: Sphere centre :math:`P_0` in the optical frame, in metres.
        radius: Sphere radius :math:`R` in metres.
        intrinsics: The camera.

    Raises:
        GeometryError: If the sphere is not wholly in front of the camera plane
            (:math:`Z_0 \le R`), where its image is not a bounded ellipse.
    """
    p0 = np.asarray(center, dtype=float)
    if radius <= 0.0:
        raise GeometryError(f"sphere radius must be positive, got {radius}")
    if p0[2] <= radius:
        raise GeometryError("sphere is not wholly in front of the camera")
    beta = p0 @ p0 - radius**2
    cone = beta * np.eye(3) - np.outer(p0, p0)
    k_inv = np.linalg.inv(intrinsics.matrix)
    conic = k_inv.T @ cone @ k_inv
    a2, b = conic[:2, :2], conic[:2, 2]
    centre = -np.linalg.solve(a2, b)
    value_at_centre = conic[2, 2] + b @ centre
    shape = -a2 / value_at_centre
    return Ellipse(centre, 0.5 * (shape + shape.T))


def sphere_from_ellipse(
    ellipse: Ellipse, radius: float, intrinsics: CameraIntrinsics
) -> np.ndarray:
    r"""The sphere centre :math:`P_0` (optical frame, metres) whose image is ``ellipse``.

    The inverse of :func:`sphere_image`. Back-projected to normalised rays, the conic
    is :math:`A = K^T C K \propto \beta I - P_0 P_0^T`: one negative eigenvalue
    :math:`-\kappa R^2` along :math:`P_0` and a double positive one :math:`\kappa\beta`.
    Hence :math:`\|P_0\| = R \sqrt{1 + \lambda_+/|\lambda_-|}` (the two positive
    eigenvalues averaged against noise), and :math:`P_0` points along the eigenvector
    of :math:`\lambda_-`, oriented to :math:`Z > 0`. Equivalently the cone's half-angle
    :math:`\alpha` obeys :math:`\sin\alpha = R/\|P_0\|`.
    """
    k = intrinsics.matrix
    cone = k.T @ ellipse.conic() @ k
    eigval, eigvec = np.linalg.eigh(0.5 * (cone + cone.T))  # Ascending.
    lam_neg, lam_pos = eigval[0], 0.5 * (eigval[1] + eigval[2])
    if not (lam_neg < 0.0 < eigval[1]):
        raise GeometryError("the ellipse is not the image of a sphere in front of the camera")
    direction = eigvec[:, 0] * np.sign(eigvec[2, 0])
    return direction * radius * np.sqrt(1.0 + lam_pos / -lam_neg)


def sphere_centre_covariance(
    depth: float, radius: float, focal_px: float, pixel_noise_px: float
) -> np.ndarray:
    """:math:`\\Sigma_c` (3, 3), optical frame, m²: the noise of a sphere centre found
    from an ellipse whose centre and semi-axes carry ``pixel_noise_px`` of noise."""
    sigma = max(float(pixel_noise_px), 1e-3)
    lateral = sigma * depth / focal_px
    along = (sigma / math.sqrt(2.0)) * depth**2 / (focal_px * radius)
    covariance = np.zeros((3, 3))  # The diagonal set in place: the QP law's every step.
    covariance[0, 0] = covariance[1, 1] = lateral**2
    covariance[2, 2] = along**2
    return covariance
