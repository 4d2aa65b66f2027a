r"""The pinhole camera: intrinsics from MuJoCo, the optical frame, and projection.

Conventions (shared by the whole project):

- Pixels: :math:`u` right, :math:`v` down, origin at the top-left *corner* of the
  top-left pixel, so pixel ``(row i, col j)`` has its centre at
  :math:`(j + 0.5, i + 0.5)`.
- Optical frame: :math:`+z` forward, :math:`+x` right, :math:`+y` down. MuJoCo
  cameras look along their :math:`-z` with :math:`+y` up, so
  :math:`R_{cv} = R_{mj} \operatorname{diag}(1, -1, -1)`, derived from the MuJoCo
  camera itself (:func:`optical_pose`): no extra site is needed.
- Projection: :math:`u = f X/Z + c_x`, :math:`v = f Y/Z + c_y`, with the focal length
  :math:`f = (H/2)/\tan(\text{fovy}/2)` in pixels (square pixels).

A real lens (OpenCV's distortion) is :class:`qp_servo.lens.Lens`; the image of a sphere
is the sphere kind's (:mod:`qp_servo.targets.sphere.geometry`).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from .exceptions import GeometryError, SceneError

#: The vertical fields of view (degrees) a camera may have: below 2 deg a target at
#: working distance fills no image, above 150 deg the pinhole model (and MuJoCo's
#: renderer) stretch the image edges beyond use (at 179 deg a 0.05 m sphere at 0.8 m
#: is under a pixel). Refused outside, with one line.
FOVY_RANGE_DEG = (2.0, 150.0)
#: Default name of the eye camera in a scene (``--camera`` chooses another).
EYE_CAMERA = "eye"
#: MuJoCo camera axes (x right, y up, looking along -z) to the optical frame
#: (x right, y down, z forward): R_cv = R_mj diag(1, -1, -1).
MUJOCO_TO_OPTICAL = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics in pixels.

    Attributes:
        width: Image width in pixels.
        height: Image height in pixels.
        f: Focal length in pixels (square pixels).
        cx: Principal point, u coordinate in pixels.
        cy: Principal point, v coordinate in pixels.
    """

    width: int
    height: int
    f: float
    cx: float
    cy: float

    @classmethod
    def from_fovy(cls, width: int, height: int, fovy_deg: float) -> CameraIntrinsics:
        r"""Intrinsics of a MuJoCo camera: :math:`f = (H/2)/\tan(\text{fovy}/2)`,
        principal point at the image centre."""
        if width <= 0 or height <= 0:
            raise GeometryError(f"image size must be positive, got {width}x{height}")
        lo, hi = FOVY_RANGE_DEG
        if not lo <= fovy_deg <= hi:
            raise GeometryError(
                f"camera fovy must be in [{lo:g}, {hi:g}] degrees, got {fovy_deg:g}"
            )
        f = 0.5 * height / np.tan(np.deg2rad(fovy_deg) / 2.0)
        return cls(width=width, height=height, f=float(f), cx=width / 2.0, cy=height / 2.0)

    @classmethod
    def from_model(
        cls,
        model: mujoco.MjModel,
        camera: str = EYE_CAMERA,
        width: int | None = None,
        height: int | None = None,
    ) -> CameraIntrinsics:
        """Intrinsics of a named MuJoCo camera at its own resolution or a given one."""
        cam_id = camera_id(model, camera)
        res = model.cam_resolution[cam_id]
        w = int(width if width is not None else res[0])
        h = int(height if height is not None else res[1])
        return cls.from_fovy(w, h, float(model.cam_fovy[cam_id]))

    @property
    def matrix(self) -> np.ndarray:
        """The 3x3 camera matrix K."""
        return np.array([[self.f, 0.0, self.cx], [0.0, self.f, self.cy], [0.0, 0.0, 1.0]])

    @property
    def principal_point(self) -> np.ndarray:
        return np.array([self.cx, self.cy])

    def project(self, points: np.ndarray) -> np.ndarray:
        """Pixels (u, v) of points given in the optical frame, shape (..., 3) -> (..., 2).

        Raises:
            GeometryError: If a point is not in front of the camera (Z <= 0).
        """
        points = np.asarray(points, dtype=float)
        z = points[..., 2]
        if np.any(z <= 0.0):
            raise GeometryError("cannot project a point at or behind the camera plane")
        uv = np.empty(points.shape[:-1] + (2,))
        uv[..., 0] = self.f * points[..., 0] / z + self.cx
        uv[..., 1] = self.f * points[..., 1] / z + self.cy
        return uv

    def contains(self, uv: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Whether pixels lie inside the image, at least ``margin`` px from its border."""
        uv = np.asarray(uv, dtype=float)
        return (
            (uv[..., 0] >= margin)
            & (uv[..., 0] <= self.width - margin)
            & (uv[..., 1] >= margin)
            & (uv[..., 1] <= self.height - margin)
        )


def optical_pose(
    model: mujoco.MjModel, data: mujoco.MjData, camera: str | int = EYE_CAMERA
) -> tuple[np.ndarray, np.ndarray]:
    """World pose of a camera's optical frame, from ``data.cam_xmat`` and ``cam_xpos``.

    Those are set by ``mj_forward`` or ``mj_camlight`` (not by ``mj_kinematics``
    alone).

    Returns:
        ``(R, p)``: rotation world-from-optical (columns are the optical axes x right,
        y down, z forward in the world frame) and the optical centre in the world
        frame, in metres.
    """
    cam_id = camera if isinstance(camera, int) else camera_id(model, camera)
    rotation = data.cam_xmat[cam_id].reshape(3, 3) @ MUJOCO_TO_OPTICAL
    return rotation, data.cam_xpos[cam_id].copy()


def camera_id(model: mujoco.MjModel, camera: str) -> int:
    """The id of a named camera.

    Raises:
        SceneError: If the model has no such camera.
    """
    cam_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    if cam_id < 0:
        names = [model.camera(i).name for i in range(model.ncam)]
        raise SceneError(
            f"no camera {camera!r} in the scene (cameras: {', '.join(names) or 'none'})"
        )
    return cam_id


def world_to_camera(points_world: np.ndarray, rotation: np.ndarray, position: np.ndarray):
    """Coordinates in the optical frame of points given in the world frame."""
    return (np.asarray(points_world, dtype=float) - position) @ rotation


def pixel_noise_sigma(sigma_px: float) -> float:
    """A detection noise's standard deviation (px) as a float, checked.

    Raises:
        ValueError: If ``sigma_px`` is negative or not finite.
    """
    sigma = float(sigma_px)
    if not np.isfinite(sigma) or sigma < 0.0:
        raise ValueError(f"sigma_px must be a finite number >= 0, got {sigma_px!r}")
    return sigma
