r"""A square fiducial marker: its geometry and what a detector reports of it.

Marker frame (the target frame of the marker descriptors): origin at the marker's
centre, :math:`x` to its right and :math:`y` towards its bottom as printed, :math:`z`
into the marker (away from a camera that faces it). A camera facing the marker upright
at distance :math:`Z^*` therefore has the identity rotation to it, and the marker
centre at :math:`(0, 0, Z^*)` in the optical frame (x right, y down, z forward).

Corners, in the fixed order every part of qp_servo uses (ArUco's order): top-left,
top-right, bottom-right, bottom-left as printed, i.e. in the marker frame
:math:`(-a, -a)`, :math:`(a, -a)`, :math:`(a, a)`, :math:`(-a, a)` with
:math:`a` = half the side.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .camera import pixel_noise_sigma
from .exceptions import InvalidDescriptor

#: Corner names in the fixed order.
CORNER_NAMES: tuple[str, ...] = ("top_left", "top_right", "bottom_right", "bottom_left")


def marker_corners(size: float) -> np.ndarray:
    """The four corners (4, 3) in the marker frame, metres, in :data:`CORNER_NAMES`
    order, for a marker of side ``size`` (m, the black square's outer edge).

    Raises:
        InvalidDescriptor: If ``size`` is not a positive number.
    """
    if not size > 0.0:
        raise InvalidDescriptor(f"marker size must be positive, got {size}")
    a = 0.5 * float(size)
    return np.array([[-a, -a, 0.0], [a, -a, 0.0], [a, a, 0.0], [-a, a, 0.0]])


@dataclass(frozen=True)
class MarkerDetection:
    """A detected marker.

    Attributes:
        marker_id: The marker's id in its dictionary.
        corners: Image corners (4, 2) in pixels (u right, v down, pixel-corner origin),
            in :data:`CORNER_NAMES` order, sub-pixel refined.
        partial: A corner lies within the detector's border margin: the marker may be
            cut by the image border, and its corners are not trustworthy.
    """

    marker_id: int
    corners: np.ndarray
    partial: bool = False

    @property
    def center(self) -> np.ndarray:
        """Mean of the four corners (px): not the projection of the marker centre."""
        return np.asarray(self.corners, dtype=float).mean(axis=0)

    def with_pixel_noise(self, sigma_px: float, rng: np.random.Generator) -> MarkerDetection:
        """This detection with Gaussian noise on its corners; see :func:`with_corner_noise`
        (every detection type has this method: the camera fault model calls it)."""
        return with_corner_noise(self, sigma_px, rng)


def with_corner_noise(
    detection: MarkerDetection, sigma_px: float, rng: np.random.Generator
) -> MarkerDetection:
    """A copy of ``detection`` with N(0, sigma_px^2) added to each corner coordinate
    (px), independently; ``partial`` is carried over. ``sigma_px = 0`` returns
    ``detection`` itself, without drawing from ``rng``.

    Raises:
        ValueError: If ``sigma_px`` is negative or not finite.
    """
    sigma = pixel_noise_sigma(sigma_px)
    if sigma == 0.0:
        return detection
    corners = np.asarray(detection.corners, dtype=float) + rng.normal(0.0, sigma, size=(4, 2))
    corners.setflags(write=False)
    return MarkerDetection(detection.marker_id, corners, detection.partial)
