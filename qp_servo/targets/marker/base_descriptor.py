r"""The base of the marker's feature descriptors: what every one of them shares (the
marker's size and desired depth, its pose from the corners, the corners' pixel error,
visibility points and pixel scale). The frames are those of :mod:`.descriptors`.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np

from ...camera import CameraIntrinsics
from ...exceptions import InvalidDescriptor
from ..base import DESIRED_DEPTH_M, FeatureDescriptor
from ..points import point_interaction_matrix
from .geometry import marker_corners
from .pose import estimate_marker_pose, pose_covariance


@dataclass(frozen=True)
class MarkerDescriptor(FeatureDescriptor):
    """A set of features of a square marker.

    Attributes:
        marker_size: The marker's side in metres (the black square's outer edge).
        desired_depth: Desired depth Z* of the marker centre in metres.
        name: The descriptor's name (:data:`MARKER_DESCRIPTOR_NAMES`).
    """

    marker_size: float
    desired_depth: float = DESIRED_DEPTH_M
    name: str = ""

    def __post_init__(self) -> None:
        if not self.marker_size > 0.0:
            raise InvalidDescriptor(f"marker size must be positive, got {self.marker_size}")
        if not self.desired_depth > 0.0:
            raise InvalidDescriptor(f"desired depth must be positive, got {self.desired_depth}")

    def pose(self, detection, intrinsics: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray]:
        r"""The marker's estimated pose :math:`({}^c R_o, {}^c t_o)` (m) in the optical
        frame (:func:`estimate_marker_pose`)."""
        return estimate_marker_pose(detection.corners, self.marker_size, intrinsics)

    def desired_corners(self, intrinsics: CameraIntrinsics) -> np.ndarray:
        """The corners' image (4, 2) px at the desired pose."""
        offset = np.array([0.0, 0.0, self.desired_depth])
        return intrinsics.project(marker_corners(self.marker_size) + offset)

    def measure(self, detection, intrinsics: CameraIntrinsics) -> tuple[np.ndarray, float] | None:
        """Features s and the marker centre's estimated depth Z (m) of a
        :class:`~.detection.MarkerDetection`; None if the detection is ``partial``
        (its corners are not trustworthy).

        Raises:
            GeometryError: If no pose in front of the camera fits the corners.
        """
        return None if detection.partial else self._measure(detection, intrinsics)

    def features(self, detection, intrinsics: CameraIntrinsics) -> np.ndarray:
        """Feature vector s of a detection (partial or not)."""
        return self._measure(detection, intrinsics)[0]

    @abc.abstractmethod
    def _measure(self, detection, intrinsics: CameraIntrinsics) -> tuple[np.ndarray, float]:
        """Features and centre depth, whatever the detection's ``partial`` flag."""

    def usable(self, detection) -> bool:
        """Whether :meth:`measure` can use the detection (not ``partial``)."""
        return not detection.partial

    def pixel_error(self, detection, intrinsics: CameraIntrinsics) -> np.ndarray:
        """The corners' error (8,) px against their desired image (MAE = mean |.|)."""
        corners = np.asarray(detection.corners, dtype=float).reshape(4, 2)
        return (corners - self.desired_corners(intrinsics)).ravel()

    def visibility_points(
        self, detection, depth: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """The four corners (4, 2) px, each given the centre's depth (m) (the descriptor
        has no camera here to estimate per-corner depths), each kept clear of all four
        borders (None)."""
        corners = np.asarray(detection.corners, dtype=float).reshape(4, 2)
        return corners, np.full(4, float(depth)), None

    def pixel_scale(self, intrinsics: CameraIntrinsics) -> np.ndarray:
        r"""Pixels per feature unit near :math:`s^*`, per coordinate: the RMS over the
        four corners of their image motion per unit of :math:`s_i`, the other
        coordinates fixed: column norms of :math:`L_{corners}^* L^{*-1}` taken corner by
        corner. For a square :math:`L^*` (``pose``, ``2.5d``); ``points`` are pixels
        (ones). A tilt about an axis in the image plane moves the corners little
        (about :math:`f a^2/Z^{*2}` px/rad, :math:`a` the half side): the image barely
        sees it, and its weight says so."""
        s_star = self.desired(intrinsics)
        corners = self.desired_corners(intrinsics)
        l_corners = point_interaction_matrix(corners, self.desired_depth, intrinsics)
        motion = l_corners @ np.linalg.inv(
            self.interaction_matrix(s_star, self.desired_depth, intrinsics)
        )
        per_corner = motion.reshape(4, 2, -1)
        return np.sqrt(np.mean(np.sum(per_corner**2, axis=1), axis=0))

    def _corners_of_pose(
        self, rotation: np.ndarray, translation: np.ndarray, intrinsics: CameraIntrinsics
    ) -> np.ndarray:
        return intrinsics.project(marker_corners(self.marker_size) @ rotation.T + translation)

    def marker_pose(
        self, s: np.ndarray, intrinsics: CameraIntrinsics
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """The marker's pose in the camera, :math:`({}^cR_o, {}^ct_o)` (m), that features
        ``s`` say, where they determine it (the pose descriptors); None otherwise."""
        del s, intrinsics
        return None

    def target_pose(self, s: np.ndarray, intrinsics: CameraIntrinsics):
        """The marker's pose that features ``s`` say (:meth:`marker_pose`; pose
        descriptors only, ``recovers_pose``)."""
        pose = self.marker_pose(s, intrinsics)
        if pose is None:
            raise NotImplementedError(f"descriptor {self.name} recovers no pose")
        return pose

    def pose_covariance(
        self,
        rotation: np.ndarray,
        translation: np.ndarray,
        intrinsics: CameraIntrinsics,
        pixel_noise_px: float,
    ) -> np.ndarray:
        """:func:`~.pose.pose_covariance` of this marker at that pose."""
        return pose_covariance(rotation, translation, self.marker_size, intrinsics, pixel_noise_px)

    def goal_in_camera(self, s: np.ndarray, intrinsics: CameraIntrinsics | None = None):
        r"""The desired camera in the current one. The marker is at
        :math:`({}^cR_o, {}^ct_o)` (:meth:`marker_pose`) and must be at
        :math:`(I, (0, 0, Z^*))` from the desired camera, so
        :math:`{}^cR_{c^*} = {}^cR_o` and :math:`{}^cp_{c^*} = {}^ct_o - {}^cR_o (0, 0, Z^*)`.
        None without the intrinsics or a pose."""
        pose = None if intrinsics is None else self.marker_pose(s, intrinsics)
        if pose is None:
            return None
        rotation, translation = pose
        return rotation, translation - rotation[:, 2] * self.desired_depth
