r"""Feature descriptors of the sphere and their interaction matrices.

A descriptor turns a :class:`~.detection.SphereDetection` into a feature vector
:math:`s`, gives the desired vector :math:`s^*` for the desired relative pose (the
sphere centred in the image at depth :math:`Z^*`, 0.8 m by default), and the
interaction matrix :math:`L` with :math:`\dot s = L \, \xi`, where
:math:`\xi = (v, \omega)` is the camera twist in the optical frame (m/s, rad/s).

Point descriptors (the paper's): the feature vector stacks pixel coordinates
:math:`(u_1, v_1, u_2, v_2, \ldots)` and each point gets the point interaction matrix
(paper eq. 1, with erratum 1 corrected), in centred pixels
:math:`\bar u = u - c_x`, :math:`\bar v = v - c_y`:

.. math::

    L_p = \begin{bmatrix}
      -f/Z & 0 & \bar u/Z & \bar u \bar v/f & -(f^2 + \bar u^2)/f & \bar v \\
      0 & -f/Z & \bar v/Z & (f^2 + \bar v^2)/f & -\bar u \bar v/f & -\bar u
    \end{bmatrix}

- ``centroid`` (2 features): the blob centroid (paper 3.1).
- ``line`` (6): centroid + the silhouette points straight above and below it
  (angles 90 and 270 deg), the paper's "extreme y" points (3.2).
- ``triangle`` (6): three silhouette points at 90, 210 and 330 deg, an equilateral
  triangle around the circumference (3.3).

The depth :math:`Z` in :math:`L_p` is the sphere centre's, estimated from the
apparent size (known radius :math:`R`, :func:`~.geometry.sphere_from_ellipse`).
Silhouette points are not fixed 3-D points (design erratum 5), so for them
:math:`L_p` is the paper's approximation, not the exact derivative.

- ``sphere`` (3): the exact, rank-3 spherical-projection features of Fomena &
  Chaumette (2007), :math:`s = P_0/R` with :math:`P_0` the sphere centre in the
  optical frame, recovered exactly from the image ellipse, and

  .. math::

      L_s = \begin{bmatrix} -\tfrac{1}{R} I_3 & [s]_\times \end{bmatrix},

  since a static point obeys :math:`\dot P_0 = -v - \omega \times P_0`.
  Its pixel error (for MAE) is that of the ellipse centre and equal-area radius.
"""

from __future__ import annotations

import abc
import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...camera import CameraIntrinsics
from ...exceptions import InvalidDescriptor, hint
from ..base import DESIRED_DEPTH_M, FeatureDescriptor
from ..points import point_interaction_matrix, skew
from .geometry import Ellipse, sphere_centre_covariance, sphere_from_ellipse, sphere_image

#: The blob's extreme points each face one border (left, right, top, bottom).
_EXTREME_POINT_BORDERS = np.eye(4, dtype=bool)


@dataclass(frozen=True)
class Descriptor(FeatureDescriptor):
    """A set of image features of the sphere.

    Attributes:
        sphere_radius: The sphere's known radius R in metres (read from the scene:
            :attr:`.target.SphereTarget.radius`).
        desired_depth: Desired depth Z* of the sphere centre in metres.
    """

    sphere_radius: float
    desired_depth: float = DESIRED_DEPTH_M

    name: str = ""

    def __post_init__(self) -> None:
        if self.sphere_radius <= 0.0:
            raise InvalidDescriptor(f"sphere radius must be positive, got {self.sphere_radius}")
        if self.desired_depth <= self.sphere_radius:
            raise InvalidDescriptor(
                f"desired depth must exceed the sphere radius, got {self.desired_depth}"
            )

    def depth(self, ellipse: Ellipse, intrinsics: CameraIntrinsics) -> float:
        """Depth Z of the sphere centre in metres, from the image ellipse and R."""
        return float(sphere_from_ellipse(ellipse, self.sphere_radius, intrinsics)[2])

    def desired_ellipse(self, intrinsics: CameraIntrinsics) -> Ellipse:
        """Image of the sphere at the desired pose: centred on the optical axis at Z*
        (the same every step: computed once per Z*, R and camera)."""
        return _desired_ellipse(self.desired_depth, self.sphere_radius, intrinsics)

    @abc.abstractmethod
    def features_from_ellipse(self, ellipse: Ellipse, intrinsics: CameraIntrinsics) -> np.ndarray:
        """Feature vector s of a sphere whose image is ``ellipse``."""

    def features(self, detection, intrinsics: CameraIntrinsics) -> np.ndarray:
        """Feature vector s of a :class:`~.detection.SphereDetection`."""
        return self.features_from_ellipse(detection.ellipse, intrinsics)

    def measure_ellipse(
        self, ellipse: Ellipse, intrinsics: CameraIntrinsics
    ) -> tuple[np.ndarray, float]:
        """Feature vector s and sphere-centre depth Z (m) of an image ellipse, together."""
        return self.features_from_ellipse(ellipse, intrinsics), self.depth(ellipse, intrinsics)

    def measure(self, detection, intrinsics: CameraIntrinsics) -> tuple[np.ndarray, float] | None:
        """Features s and depth Z (m) of a :class:`~.detection.SphereDetection`;
        None when the detection cannot be used (cut by the image border: its
        silhouette points and moments are not trustworthy).

        Raises:
            GeometryError: If the ellipse is not the image of a sphere in front.
        """
        if detection.truncated:
            return None
        return self.measure_ellipse(detection.ellipse, intrinsics)

    def visibility_points(
        self, detection, depth: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        r"""Image points (m, 2) px that must stay in view, their depths (m,) m, and which
        borders (left, right, top, bottom) each must keep clear of, (m, 4) bool, or None
        for all four: the blob's four extreme points :math:`c - r e_u` (left border),
        :math:`c + r e_u` (right), :math:`c - r e_v` (top), :math:`c + r e_v` (bottom),
        centre c, apparent radius r, at the centre's depth."""
        c, r = np.asarray(detection.center, dtype=float), float(detection.radius)
        points = c + np.array([[-r, 0.0], [r, 0.0], [0.0, -r], [0.0, r]])
        return points, np.full(4, float(depth)), _EXTREME_POINT_BORDERS

    def desired(self, intrinsics: CameraIntrinsics) -> np.ndarray:
        """Desired feature vector s*."""
        return self.features_from_ellipse(self.desired_ellipse(intrinsics), intrinsics)

    def pixel_error(self, detection, intrinsics: CameraIntrinsics) -> np.ndarray:
        """Per-coordinate error in pixels of a detection against the desired image
        (MAE = mean |.|)."""
        return self.ellipse_pixel_error(detection.ellipse, intrinsics)

    def usable(self, detection) -> bool:
        """Whether :meth:`measure` can use the detection (not cut by the border)."""
        return not detection.truncated

    @abc.abstractmethod
    def ellipse_pixel_error(self, ellipse: Ellipse, intrinsics: CameraIntrinsics) -> np.ndarray:
        """:meth:`pixel_error` of a sphere whose image is ``ellipse``."""


@dataclass(frozen=True)
class PointDescriptor(Descriptor):
    """Features: the ellipse centre (optional) and silhouette points at fixed angles.

    Attributes:
        with_centroid: Whether the first point is the blob centroid.
        angles_deg: Image angles of the silhouette points (counter-clockwise, 90 = up).
    """

    with_centroid: bool = True
    angles_deg: tuple[float, ...] = ()

    @property
    def feature_names(self) -> tuple[str, ...]:
        names = ["c"] if self.with_centroid else []
        names += [f"p{int(a)}" for a in self.angles_deg]
        return tuple(f"{n}.{axis}" for n in names for axis in ("u", "v"))

    def features_from_ellipse(self, ellipse: Ellipse, intrinsics: CameraIntrinsics) -> np.ndarray:
        points = []
        if self.with_centroid:
            points.append(ellipse.center[None, :])
        if self.angles_deg:
            points.append(ellipse.point_at(np.deg2rad(np.asarray(self.angles_deg))))
        return np.concatenate(points).ravel()

    def interaction_matrix(
        self, s: np.ndarray, depth: float, intrinsics: CameraIntrinsics
    ) -> np.ndarray:
        return point_interaction_matrix(s.reshape(-1, 2), depth, intrinsics)

    def image_points(self, s: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
        return np.asarray(s, dtype=float).reshape(-1, 2)

    def ellipse_pixel_error(self, ellipse: Ellipse, intrinsics: CameraIntrinsics) -> np.ndarray:
        return self.features_from_ellipse(ellipse, intrinsics) - self.desired(intrinsics)

    def pixel_scale(self, intrinsics: CameraIntrinsics) -> np.ndarray:
        return np.ones(self.size)


@dataclass(frozen=True)
class SphereDescriptor(Descriptor):
    r"""Exact rank-3 features :math:`s = P_0 / R` (Fomena & Chaumette 2007)."""

    @property
    def feature_names(self) -> tuple[str, ...]:
        return ("s.x", "s.y", "s.z")

    @property
    def feature_units(self) -> tuple[str, ...]:
        return ("sphere radii",) * 3

    @property
    def depth_coordinates(self) -> tuple[int, ...]:
        return (2,)

    def features_from_ellipse(self, ellipse: Ellipse, intrinsics: CameraIntrinsics) -> np.ndarray:
        return sphere_from_ellipse(ellipse, self.sphere_radius, intrinsics) / self.sphere_radius

    def measure_ellipse(
        self, ellipse: Ellipse, intrinsics: CameraIntrinsics
    ) -> tuple[np.ndarray, float]:
        center = sphere_from_ellipse(ellipse, self.sphere_radius, intrinsics)  # One fit.
        return center / self.sphere_radius, float(center[2])

    recovers_point = True

    def target_point(self, s: np.ndarray) -> np.ndarray:
        """The sphere centre :math:`P_0 = R s` (optical frame, m) of features s."""
        return self.sphere_radius * np.asarray(s, dtype=float)

    def features_of_point(self, p0: np.ndarray) -> np.ndarray:
        """Features :math:`s = P_0 / R` of a sphere centre (optical frame, m); their rate
        under the target's own motion is :math:`\\dot P_0 / R`."""
        return np.asarray(p0, dtype=float) / self.sphere_radius

    def point_covariance(
        self, depth: float, intrinsics: CameraIntrinsics, pixel_noise_px: float
    ) -> np.ndarray:
        """:func:`~.geometry.sphere_centre_covariance` of this sphere's radius."""
        return sphere_centre_covariance(depth, self.sphere_radius, intrinsics.f, pixel_noise_px)

    def interaction_matrix(
        self, s: np.ndarray, depth: float, intrinsics: CameraIntrinsics
    ) -> np.ndarray:
        del depth, intrinsics  # L_s depends on s and R only.
        lmat = np.empty((3, 6))
        lmat[:, :3] = -np.eye(3) / self.sphere_radius
        lmat[:, 3:] = skew(np.asarray(s, dtype=float))
        return lmat

    def image_points(self, s: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
        """The ellipse centre and its four boundary points at 0, 90, 180, 270 deg."""
        ellipse = sphere_image(np.asarray(s) * self.sphere_radius, self.sphere_radius, intrinsics)
        ring = ellipse.point_at(np.deg2rad([0.0, 90.0, 180.0, 270.0]))
        return np.vstack([ellipse.center, ring])

    def ellipse_pixel_error(self, ellipse: Ellipse, intrinsics: CameraIntrinsics) -> np.ndarray:
        desired = self.desired_ellipse(intrinsics)
        return np.concatenate([ellipse.center - desired.center, [ellipse.radius - desired.radius]])

    def pixel_scale(self, intrinsics: CameraIntrinsics) -> np.ndarray:
        r"""Near :math:`s^*`: :math:`\partial u/\partial s_x = fR/Z^*` and, through the
        apparent radius :math:`r \approx fR/Z`, :math:`|\partial r/\partial s_z| =
        fR^2/Z^{*2}`."""
        lateral = intrinsics.f * self.sphere_radius / self.desired_depth
        depth = lateral * self.sphere_radius / self.desired_depth
        return np.array([lateral, lateral, depth])


@functools.lru_cache(maxsize=32)
def _desired_ellipse(depth: float, radius: float, intrinsics: CameraIntrinsics) -> Ellipse:
    """:meth:`Descriptor.desired_ellipse`, memoised (a pure function of its arguments;
    its arrays are read-only, since every caller shares them)."""
    ellipse = sphere_image(np.array([0.0, 0.0, depth]), radius, intrinsics)
    ellipse.center.setflags(write=False)
    ellipse.shape.setflags(write=False)
    return ellipse


#: Each descriptor of the sphere: its class and the fields that make it.
_DESCRIPTORS: dict[str, tuple[type[Descriptor], dict]] = {
    "centroid": (PointDescriptor, {"with_centroid": True, "angles_deg": ()}),
    "line": (PointDescriptor, {"with_centroid": True, "angles_deg": (90.0, 270.0)}),
    "triangle": (PointDescriptor, {"with_centroid": False, "angles_deg": (90.0, 210.0, 330.0)}),
    "sphere": (SphereDescriptor, {}),
}
#: The sphere's descriptor names, in documentation order.
DESCRIPTOR_NAMES = tuple(_DESCRIPTORS)


def make_descriptor(
    name: str,
    sphere_radius: float,
    desired_depth: float = DESIRED_DEPTH_M,
) -> Descriptor:
    """A descriptor by name: ``centroid``, ``line``, ``triangle`` or ``sphere``, for a
    sphere of radius ``sphere_radius`` (m) held at depth ``desired_depth`` (m).

    Raises:
        InvalidDescriptor: For an unknown name or invalid R, Z*.
    """
    check_descriptor_name(name)
    cls, fields = _DESCRIPTORS[name]
    return cls(sphere_radius=sphere_radius, desired_depth=desired_depth, name=name, **fields)


def check_descriptor_name(name: str, names: Sequence[str] = DESCRIPTOR_NAMES) -> None:
    """Raise :class:`InvalidDescriptor` (with a hint) unless ``name`` is in ``names``
    (default :data:`DESCRIPTOR_NAMES`, the sphere's)."""
    if name not in names:
        raise InvalidDescriptor(
            f"unknown descriptor {name!r} (choose from: {', '.join(names)}){hint(name, names)}"
        )
