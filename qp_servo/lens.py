r"""The real camera: intrinsics with OpenCV's lens distortion, and the map from its
pixels to the ideal pinhole every law and descriptor works in.

A :class:`Lens` is OpenCV's camera model (``cv2.calibrateCamera``'s): focal lengths
:math:`f_x, f_y`, principal point :math:`(c_x, c_y)` (px, **qp_servo's pixel
convention**: origin at the top-left corner of the image, the first pixel's centre at
(0.5, 0.5)) and the distortion :math:`(k_1, k_2, p_1, p_2, k_3)`. An ideal normalised
point :math:`(x, y) = (X/Z, Y/Z)` (optical frame: x right, y down, z forward) is
distorted, with :math:`r^2 = x^2 + y^2`, to

.. math::

    x_d &= x\,s + 2 p_1 x y + p_2 (r^2 + 2 x^2), \qquad
    y_d = y\,s + p_1 (r^2 + 2 y^2) + 2 p_2 x y, \qquad
    s = 1 + k_1 r^2 + k_2 r^4 + k_3 r^6

and seen at the pixel :math:`(f_x x_d + c_x,\ f_y y_d + c_y)`.

**The law's camera.** Laws and descriptors use a pinhole :class:`~qp_servo.camera.
CameraIntrinsics` with one focal length and no distortion. :attr:`Lens.pinhole` is that
camera: the same image size and principal point, :math:`f = \sqrt{f_x f_y}`.
:meth:`Lens.to_pinhole` maps a real pixel to the pinhole pixel of the same ray,
:math:`(f x + c_x, f y + c_y)` with :math:`(x, y)` the undistorted normalised point
(:meth:`Lens.normalized`: Newton's method, checked against ``cv2.undistortPoints``); this
absorbs the distortion and :math:`f_x \ne f_y` alike, so every interaction
matrix stays the pinhole's. Detections are mapped by their own
``undistorted(lens)`` (:mod:`qp_servo.targets.base`).

(The normalisation :math:`x = (u - c_x)/f_x` is the same in either pixel convention
when :math:`u` and :math:`c_x` are in the same one, so OpenCV's functions are called
here with qp_servo's coordinates and principal point as they are.)

Files: :meth:`Lens.load` and :meth:`Lens.save` go through
:mod:`qp_servo.calibration.files` (intrinsics JSON, or OpenCV's YAML for ``.yaml``,
``.yml`` and ``.xml``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from .calibration.camera_matrix import camera_matrix, check_distortion
from .calibration.distortion import UNDISTORT_CRITERIA
from .calibration.errors import CalibrationError
from .calibration.files import (
    IntrinsicsRecord,
    load_intrinsics,
    load_opencv_yaml,
    save_intrinsics,
    save_opencv_yaml,
)
from .camera import CameraIntrinsics

#: File suffixes read and written as OpenCV's ``cv2.FileStorage`` YAML (or XML).
OPENCV_SUFFIXES = (".yaml", ".yml", ".xml")
#: Point sets larger than this are undistorted by Newton's method, smaller ones by
#: ``cv2.undistortPoints`` (:meth:`Lens.normalized`).
DENSE_POINTS = 64
#: Newton iterations of :meth:`Lens.normalized` before a point goes to OpenCV, and the
#: residual (normalised units, ~1e-10 px) at which it stops.
NEWTON_ITERATIONS = 10
NEWTON_TOLERANCE = 1e-12
#: Largest round-trip error (px) of :meth:`Lens.check_invertible`.
ROUND_TRIP_TOLERANCE_PX = 1e-3


@dataclass(frozen=True)
class Lens:
    """A camera's intrinsics with OpenCV's distortion, px, qp_servo's pixel convention.

    Attributes:
        width: Image width, px.
        height: Image height, px.
        fx: Horizontal focal length, px.
        fy: Vertical focal length, px.
        cx: Principal point u, px (corner origin: OpenCV's ``cx`` + 0.5).
        cy: Principal point v, px.
        distortion: ``(k1, k2, p1, p2, k3)``.

    Raises:
        CalibrationError: A non-positive size or focal length, a non-finite value, or
            a distortion that is not 4 or 5 coefficients.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for key in ("width", "height"):
            value = getattr(self, key)
            if isinstance(value, bool) or int(value) != value or value <= 0:
                raise CalibrationError(f"lens {key} must be a positive whole number of px")
            set_(self, key, int(value))
        for key in ("fx", "fy", "cx", "cy"):
            value = float(getattr(self, key))
            if not math.isfinite(value):
                raise CalibrationError(f"lens {key} must be finite, got {value}")
            set_(self, key, value)
        if self.fx <= 0.0 or self.fy <= 0.0:
            raise CalibrationError(f"lens focal lengths must be positive: {self.fx}, {self.fy}")
        set_(self, "distortion", tuple(float(v) for v in check_distortion(self.distortion)))

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_intrinsics(cls, intrinsics: CameraIntrinsics, distortion: object = None) -> Lens:
        """The pinhole ``intrinsics`` (e.g. a MuJoCo camera's) seen through
        ``distortion`` (``(k1, k2, p1, p2[, k3])``, None: none)."""
        return cls(
            intrinsics.width,
            intrinsics.height,
            intrinsics.f,
            intrinsics.f,
            intrinsics.cx,
            intrinsics.cy,
            tuple(check_distortion(distortion)),
        )

    @classmethod
    def from_record(cls, record: IntrinsicsRecord) -> Lens:
        """The lens of an intrinsics file's record (its ``K`` in OpenCV's convention)."""
        K = record.K_qp_servo
        width, height = record.image_size
        return cls(width, height, K[0, 0], K[1, 1], K[0, 2], K[1, 2], tuple(record.distortion))

    @classmethod
    def load(cls, path: str | Path) -> Lens:
        """Read an intrinsics JSON file, or OpenCV's YAML / XML (by the suffix).

        Raises:
            CalibrationError: Unreadable or malformed (one line naming file and field).
        """
        path = Path(path)
        if path.suffix.lower() in OPENCV_SUFFIXES:
            return cls.from_record(load_opencv_yaml(path))
        return cls.from_record(load_intrinsics(path))

    def save(self, path: str | Path, rms_px: float | None = None) -> None:
        """Write the intrinsics JSON file (OpenCV's YAML for ``.yaml``, ``.yml``, ``.xml``)."""
        path = Path(path)
        size = (self.width, self.height)
        writer = save_opencv_yaml if path.suffix.lower() in OPENCV_SUFFIXES else save_intrinsics
        writer(path, self.K_opencv, np.array(self.distortion), size, rms_px)

    # ------------------------------------------------------------------ properties

    @property
    def K(self) -> np.ndarray:
        """The 3x3 camera matrix, px, qp_servo's convention."""
        return camera_matrix(self.fx, self.fy, self.cx, self.cy)

    @property
    def K_opencv(self) -> np.ndarray:
        """The 3x3 camera matrix, px, OpenCV's convention (principal point - 0.5)."""
        return camera_matrix(self.fx, self.fy, self.cx - 0.5, self.cy - 0.5)

    @property
    def distorted(self) -> bool:
        """Whether any distortion coefficient is non-zero."""
        return any(v != 0.0 for v in self.distortion)

    @property
    def size(self) -> tuple[int, int]:
        """``(width, height)``, px."""
        return self.width, self.height

    @property
    def pinhole(self) -> CameraIntrinsics:
        r"""The ideal camera the law sees: this size and principal point,
        :math:`f = \sqrt{f_x f_y}` (px), no distortion."""
        return CameraIntrinsics(
            self.width, self.height, math.sqrt(self.fx * self.fy), self.cx, self.cy
        )

    # ------------------------------------------------------------------ maps

    def normalized(self, points_px: np.ndarray) -> np.ndarray:
        r"""Ideal normalised coordinates :math:`(x, y)` (..., 2) of real pixels (..., 2).

        Up to :data:`DENSE_POINTS` points go to ``cv2.undistortPoints``
        (:data:`~qp_servo.calibration.distortion.UNDISTORT_CRITERIA`: iterated to
        convergence). More (the sphere's pixels,
        :mod:`qp_servo.targets.sphere.undistortion`) are solved by Newton's method on
        :math:`D(x) = x_d` with the Jacobian of :meth:`distortion_jacobian`, from
        :math:`x = x_d`: it converges quadratically (4 iterations to 1e-12 over a
        640x480 image with :math:`k_1 = -0.25`), where OpenCV's fixed-point iteration
        needs ~20 near the image's corners (9000 points: 2.3 ms against 11 ms). Both
        agree to 1e-8 px (tested); a point Newton leaves unconverged after
        :data:`NEWTON_ITERATIONS` goes to OpenCV.
        """
        points = np.asarray(points_px, dtype=np.float64)
        flat = points.reshape(-1, 2)
        if len(flat) == 0:
            return np.zeros(points.shape)
        if not self.distorted:
            xy = (flat - [self.cx, self.cy]) / [self.fx, self.fy]
        elif len(flat) <= DENSE_POINTS:
            xy = self._opencv_normalized(flat)
        else:
            xy = self._newton_normalized(flat)
        return xy.reshape(points.shape)

    def _opencv_normalized(self, flat: np.ndarray) -> np.ndarray:
        ideal = cv2.undistortPoints(
            flat.reshape(-1, 1, 2), self.K, np.array(self.distortion), criteria=UNDISTORT_CRITERIA
        )
        return ideal.reshape(-1, 2)

    def _newton_normalized(self, flat: np.ndarray) -> np.ndarray:
        k1, k2, p1, p2, k3 = self.distortion
        xd = (flat[:, 0] - self.cx) / self.fx
        yd = (flat[:, 1] - self.cy) / self.fy
        x, y = xd.copy(), yd.copy()
        for _ in range(NEWTON_ITERATIONS):
            r2 = x * x + y * y
            s = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
            g = 2.0 * k1 + r2 * (4.0 * k2 + 6.0 * k3 * r2)
            ex = x * s + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x) - xd
            ey = y * s + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y - yd
            worst = max(float(np.max(np.abs(ex))), float(np.max(np.abs(ey))))
            if worst < NEWTON_TOLERANCE:
                break
            a = s + g * x * x + 2.0 * p1 * y + 6.0 * p2 * x
            b = g * x * y + 2.0 * p1 * x + 2.0 * p2 * y
            d = s + g * y * y + 6.0 * p1 * y + 2.0 * p2 * x
            det = a * d - b * b
            x = x - (d * ex - b * ey) / det
            y = y - (a * ey - b * ex) / det
        xy = np.column_stack([x, y])
        residual = self._distort(xy) - np.column_stack([xd, yd])
        stuck = ~np.all(np.abs(residual) < NEWTON_TOLERANCE, axis=1)
        if np.any(stuck):
            xy[stuck] = self._opencv_normalized(flat[stuck])
        return xy

    def _distort(self, xy: np.ndarray) -> np.ndarray:
        """The distortion of ideal normalised points (n, 2) (the module's formula)."""
        k1, k2, p1, p2, k3 = self.distortion
        x, y = xy[:, 0], xy[:, 1]
        r2 = x * x + y * y
        s = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        return np.column_stack(
            [
                x * s + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
                y * s + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y,
            ]
        )

    def to_pinhole(self, points_px: np.ndarray) -> np.ndarray:
        """The pinhole pixels (..., 2) of the rays seen at real pixels (..., 2), px."""
        pinhole = self.pinhole
        return pinhole.f * self.normalized(points_px) + np.array([pinhole.cx, pinhole.cy])

    def from_pinhole(self, points_px: np.ndarray) -> np.ndarray:
        """Where the real camera sees the rays of pinhole pixels (..., 2), px."""
        points = np.asarray(points_px, dtype=np.float64)
        flat = points.reshape(-1, 2)
        if flat.shape[0] == 0:
            return points.copy()
        pinhole = self.pinhole
        rays = np.column_stack(
            [(flat - [pinhole.cx, pinhole.cy]) / pinhole.f, np.ones(len(flat))]
        ).reshape(-1, 1, 3)
        image, _ = cv2.projectPoints(
            rays, np.zeros(3), np.zeros(3), self.K, np.array(self.distortion)
        )
        return image.reshape(points.shape)

    def distortion_jacobian(self, normalized: np.ndarray) -> np.ndarray:
        r"""The Jacobian :math:`\partial (x_d, y_d)/\partial (x, y)` (..., 2, 2) of the
        distortion at ideal normalised points (..., 2):

        .. math::

            \frac{\partial x_d}{\partial x} = s + g x^2 + 2 p_1 y + 6 p_2 x, \quad
            \frac{\partial x_d}{\partial y} = g x y + 2 p_1 x + 2 p_2 y,

            \frac{\partial y_d}{\partial x} = g x y + 2 p_1 x + 2 p_2 y, \quad
            \frac{\partial y_d}{\partial y} = s + g y^2 + 6 p_1 y + 2 p_2 x,

        with :math:`g = 2 k_1 + 4 k_2 r^2 + 6 k_3 r^4` (:math:`\partial s/\partial x =
        g x`)."""
        k1, k2, p1, p2, k3 = self.distortion
        xy = np.asarray(normalized, dtype=np.float64)
        x, y = xy[..., 0], xy[..., 1]
        r2 = x * x + y * y
        s = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        g = 2.0 * k1 + r2 * (4.0 * k2 + 6.0 * k3 * r2)
        cross = g * x * y + 2.0 * p1 * x + 2.0 * p2 * y
        out = np.empty(xy.shape[:-1] + (2, 2))
        out[..., 0, 0] = s + g * x * x + 2.0 * p1 * y + 6.0 * p2 * x
        out[..., 0, 1] = cross
        out[..., 1, 0] = cross
        out[..., 1, 1] = s + g * y * y + 6.0 * p1 * y + 2.0 * p2 * x
        return out

    def pinhole_area_scale(self, normalized: np.ndarray) -> np.ndarray:
        r"""Pinhole area per real pixel area, :math:`|\det \partial p_u/\partial p_d| =
        f^2 / (f_x f_y \det J_d)`, at ideal normalised points (..., 2) (:math:`J_d` =
        :meth:`distortion_jacobian`; 1 everywhere without distortion)."""
        jac = self.distortion_jacobian(normalized)
        det = jac[..., 0, 0] * jac[..., 1, 1] - jac[..., 0, 1] * jac[..., 1, 0]
        return (self.pinhole.f**2 / (self.fx * self.fy)) / np.abs(det)

    # ------------------------------------------------------------------ checks

    def check_size(self, width: int, height: int, what: str = "the camera's images") -> None:
        """Refuse images of another size than the calibration's.

        Raises:
            CalibrationError: ``(width, height)`` differs from :attr:`size` (one line).
        """
        if (int(width), int(height)) != self.size:
            raise CalibrationError(
                f"the calibration is for {self.width}x{self.height} images, "
                f"{what} are {width}x{height}: calibrate that camera mode"
            )

    def check_invertible(self, samples: int = 64) -> None:
        """Refuse a lens that folds its image: one that maps two rays to one pixel
        inside the image, where no undistortion is defined.

        Checked on the image's border and a ``samples`` x ``samples`` grid: each real
        pixel, undistorted then distorted again, comes back within
        :data:`ROUND_TRIP_TOLERANCE_PX`, and the distortion's Jacobian determinant is
        positive there.

        Raises:
            CalibrationError: The lens folds the image (one line).
        """
        if not self.distorted:
            return  # A pinhole is one-to-one.
        u = np.linspace(0.0, self.width, samples)
        v = np.linspace(0.0, self.height, samples)
        grid = np.stack(np.meshgrid(u, v), axis=-1).reshape(-1, 2)
        normalized = self.normalized(grid)
        back = self.from_pinhole(self.pinhole.f * normalized + [self.cx, self.cy])
        gap = float(np.max(np.linalg.norm(back - grid, axis=1)))
        det = np.linalg.det(self.distortion_jacobian(normalized))
        if not (np.all(np.isfinite(normalized)) and gap <= ROUND_TRIP_TOLERANCE_PX):
            raise CalibrationError(
                f"distortion {list(self.distortion)} folds the {self.width}x{self.height} "
                f"image (undistorting and distorting again misses by {gap:.3g} px)"
            )
        if not np.all(det > 0.0):
            raise CalibrationError(
                f"distortion {list(self.distortion)} folds the {self.width}x{self.height} "
                f"image (its Jacobian changes sign)"
            )
