r"""What the camera looks at: a sphere or a square marker, read from the scene.

The target is the scene's mocap body ``target_body``:

- a **sphere** when that body has a sphere geom (its radius);
- a **marker** when the scene declares ``<custom><numeric name="marker_size"/>``
  (and optionally ``marker_id``, ``marker_dictionary``): the body frame is the marker
  frame of :mod:`qp_servo.marker`.

Each target kind gives its default detector and its ground-truth errors for the
metrics (simulator truth, never seen by a law): the image error of its centre or
corners against the desired image, and the depth error :math:`|Z - Z^*|`.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from .camera import CameraIntrinsics, sphere_image
from .exceptions import GeometryError, SceneError
from .marker import marker_corners


@dataclass(frozen=True)
class SphereTarget:
    """A sphere of radius ``radius`` (m)."""

    radius: float
    kind: str = "sphere"

    @property
    def descriptor_names(self) -> tuple[str, ...]:
        """The descriptors of a sphere (:mod:`qp_servo.features`)."""
        from .features import DESCRIPTOR_NAMES

        return DESCRIPTOR_NAMES

    def descriptor(self, name: str, desired_depth: float):
        """The descriptor ``name`` of this sphere, held at ``desired_depth`` (m)."""
        from .features import make_descriptor

        check_kind(name, self)
        return make_descriptor(name, self.radius, desired_depth)

    def detector(self, model: mujoco.MjModel):
        """The default detector: :class:`qp_servo.vision.SphereDetector` (the
        full-frame :func:`~qp_servo.vision.detect_sphere` result, found in a region of
        interest around the last blob)."""
        from .vision import SphereDetector

        return SphereDetector()

    def image_error(
        self, rotation: np.ndarray, position: np.ndarray, intrinsics: CameraIntrinsics, depth: float
    ) -> float:
        """Distance (px) of the sphere's exact image centre from the principal point (its
        desired position); NaN if the sphere is not wholly in front of the camera.
        ``rotation`` (camera-from-target) is unused: a sphere has no orientation."""
        del rotation, depth
        try:
            centre = sphere_image(position, self.radius, intrinsics).center
        except GeometryError:
            return float("nan")
        return float(np.linalg.norm(centre - intrinsics.principal_point))

    def in_view(self, rotation, position, intrinsics: CameraIntrinsics) -> bool:
        """Whether the sphere is in front of the camera with its image centre in view."""
        del rotation
        if position[2] <= self.radius:
            return False
        try:
            centre = sphere_image(position, self.radius, intrinsics).center
        except GeometryError:
            return False
        return bool(intrinsics.contains(centre))


@dataclass(frozen=True)
class MarkerTarget:
    """A square marker of side ``size`` (m) from ``dictionary``, id ``marker_id``."""

    size: float
    dictionary: str
    marker_id: int
    kind: str = "marker"

    @property
    def descriptor_names(self) -> tuple[str, ...]:
        """The descriptors of a marker (:mod:`qp_servo.marker_features`)."""
        from .marker_features import MARKER_DESCRIPTOR_NAMES

        return MARKER_DESCRIPTOR_NAMES

    def descriptor(self, name: str, desired_depth: float):
        """The descriptor ``name`` of this marker, held facing the camera at
        ``desired_depth`` (m)."""
        from .marker_features import make_marker_descriptor

        check_kind(name, self)
        return make_marker_descriptor(name, self.size, desired_depth)

    def detector(self, model: mujoco.MjModel):
        """The default detector: :class:`qp_servo.marker_vision.MarkerDetector`."""
        from .marker_vision import MarkerDetector

        return MarkerDetector(self.dictionary, self.marker_id)

    def corners_in_camera(self, rotation: np.ndarray, position: np.ndarray) -> np.ndarray:
        """The corners (4, 3) in the optical frame, for the marker at that pose
        (camera-from-marker rotation and position, m)."""
        return marker_corners(self.size) @ np.asarray(rotation).T + position

    def image_error(
        self, rotation: np.ndarray, position: np.ndarray, intrinsics: CameraIntrinsics, depth: float
    ) -> float:
        """Mean distance (px) of the exact corner images from the desired ones (the
        marker facing the camera upright at ``depth``); NaN if a corner is behind."""
        try:
            now = intrinsics.project(self.corners_in_camera(rotation, position))
            goal = intrinsics.project(self.corners_in_camera(np.eye(3), np.array([0, 0, depth])))
        except GeometryError:
            return float("nan")
        return float(np.mean(np.linalg.norm(now - goal, axis=1)))

    def in_view(self, rotation, position, intrinsics: CameraIntrinsics) -> bool:
        """Whether every corner is in front of the camera and inside the image."""
        corners = self.corners_in_camera(rotation, position)
        if np.any(corners[:, 2] <= 0.0):
            return False
        return bool(np.all(intrinsics.contains(intrinsics.project(corners))))


Target = SphereTarget | MarkerTarget


def all_descriptor_names() -> tuple[str, ...]:
    """Every descriptor name, of both target kinds."""
    from .features import DESCRIPTOR_NAMES
    from .marker_features import MARKER_DESCRIPTOR_NAMES

    return DESCRIPTOR_NAMES + MARKER_DESCRIPTOR_NAMES


def check_descriptor_name(name: str) -> None:
    """Raise :class:`InvalidDescriptor` (with a hint) unless ``name`` is a descriptor
    of some target kind."""
    from .features import check_descriptor_name as check

    check(name, all_descriptor_names())


def check_kind(name: str, target: Target) -> None:
    """Raise :class:`InvalidDescriptor` unless descriptor ``name`` fits the target."""
    from .exceptions import InvalidDescriptor

    check_descriptor_name(name)
    if name not in target.descriptor_names:
        raise InvalidDescriptor(
            f"descriptor {name} needs another target: this scene's is a {target.kind} "
            f"(its descriptors: {', '.join(target.descriptor_names)})"
        )


def target_from_model(model: mujoco.MjModel, body: str, scene: str) -> Target:
    """The scene's target: a marker if the scene declares one, else the body's sphere.

    Raises:
        SceneError: No such body, not a mocap body, neither a sphere nor a marker, or an
            invalid marker (size <= 0, unknown dictionary or id); one line.
    """
    body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
    if body_id < 0:
        raise SceneError(f"scene {scene}: no target body {body!r} (--target-body names it)")
    if model.body_mocapid[body_id] < 0:
        raise SceneError(f"scene {scene}: target body {body!r} is not a mocap body")
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, "marker_size") >= 0:
        from .exceptions import InvalidDescriptor
        from .marker_vision import MarkerDetector, marker_size_from_model

        try:
            size = marker_size_from_model(model)
            detector = MarkerDetector.from_model(model)  # Checks the dictionary and id.
        except (InvalidDescriptor, SceneError) as exc:
            raise SceneError(f"scene {scene}: {exc}") from None
        return MarkerTarget(size, detector.dictionary, detector.marker_id)
    for gid in range(model.ngeom):
        if (
            model.geom_bodyid[gid] == body_id
            and model.geom_type[gid] == mujoco.mjtGeom.mjGEOM_SPHERE
        ):
            return SphereTarget(float(model.geom_size[gid][0]))
    raise SceneError(
        f"scene {scene}: target body {body!r} has no sphere geom and the scene declares no "
        'marker (<custom><numeric name="marker_size"/>)'
    )
