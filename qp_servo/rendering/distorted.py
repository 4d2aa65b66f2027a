r"""Rendering through a lens: what a MuJoCo camera would show with OpenCV's distortion.

MuJoCo's OpenGL renderer draws an ideal pinhole image (it ignores a camera's lens).
:class:`DistortedRenderer` renders a wider pinhole image with the same focal length
(:func:`~qp_servo.calibration.distortion.ideal_render_camera`'s extent, made symmetric
so that MuJoCo's principal point, the image centre, stays the camera's), then warps it
into the distorted image by ``cv2.remap``: each output pixel :math:`p_d` takes the
ideal image's colour at the pinhole pixel of the same ray, :math:`K_s\,U(K^{-1}p_d)`
(:func:`~qp_servo.calibration.distortion.distortion_maps`, computed once). The camera
is the MuJoCo camera's pinhole (:math:`f = (H/2)/\tan(\text{fovy}/2)`, principal point
at the centre) with the distortion ``(k1, k2, p1, p2, k3)``: :attr:`DistortedRenderer.
lens`, the truth a calibration is checked against.

Cost: the wider render (for k1 = -0.25 at 640x480 and fovy 60 deg, 802x604 px: 1.6
times the pixels) and one remap of the output (``benchmarks/calibration_sim.py`` times
both); a scene without distortion
uses :class:`~qp_servo.rendering.renderer.EyeRenderer` and pays nothing.

Interpolation: ``cv2.INTER_LINEAR`` (default) blends the ideal image's neighbouring
pixels, as a real sensor integrates the light over its pixel (the board's corners
are then located to ~0.1 px); ``cv2.INTER_NEAREST`` keeps MuJoCo's hard edges
(each output pixel wholly the colour of the nearest ideal pixel), so a segmented
blob has no blended rim.
"""

from __future__ import annotations

import copy
import math

import cv2
import mujoco
import numpy as np

from ..calibration.distortion import distortion_maps, ideal_render_camera
from ..camera import EYE_CAMERA, CameraIntrinsics, camera_id
from ..lens import Lens
from .renderer import EyeRenderer


def source_camera(lens: Lens) -> tuple[int, int]:
    """The margins ``(mx, my)`` (px, each side) of the ideal render that covers every
    source pixel of ``lens``'s image: the largest of
    :func:`~qp_servo.calibration.distortion.ideal_render_camera`'s left and right
    (top and bottom) margins, so the render stays centred on the principal point."""
    K = lens.K_opencv
    source_K, (width, height) = ideal_render_camera(K, np.array(lens.distortion), lens.size)
    left, top = int(round(source_K[0, 2] - K[0, 2])), int(round(source_K[1, 2] - K[1, 2]))
    right, bottom = width - lens.width - left, height - lens.height - top
    return max(left, right), max(top, bottom)


class DistortedRenderer:
    """Renders a MuJoCo camera's images as seen through OpenCV's lens distortion.

    The same interface as :class:`~qp_servo.rendering.renderer.EyeRenderer`
    (``render``, ``shape``, ``intrinsics``, ``close``, a context manager).

    Args:
        model: The MuJoCo model (left unchanged: the wider render uses a copy).
        distortion: ``(k1, k2, p1, p2[, k3])``.
        width: Image width, px (default: the camera's resolution).
        height: Image height, px.
        camera: The camera's name.
        interpolation: ``cv2.INTER_LINEAR`` or ``cv2.INTER_NEAREST`` (module docstring).
        cull: Skip geoms out of view (:class:`EyeRenderer`'s ``cull``).

    Raises:
        CalibrationError: A malformed distortion, or one that folds the image.
        SceneError: No such camera.
        RenderingError: No OpenGL context.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        distortion: object,
        width: int | None = None,
        height: int | None = None,
        camera: str = EYE_CAMERA,
        *,
        interpolation: int = cv2.INTER_LINEAR,
        cull: bool = True,
    ) -> None:
        self.intrinsics = CameraIntrinsics.from_model(model, camera, width, height)
        self.width, self.height = self.intrinsics.width, self.intrinsics.height
        #: The camera these images are from: the MuJoCo pinhole with the distortion.
        self.lens = Lens.from_intrinsics(self.intrinsics, distortion)
        self.lens.check_invertible()
        self.interpolation = int(interpolation)
        mx, my = source_camera(self.lens)
        source_width, source_height = self.width + 2 * mx, self.height + 2 * my
        wider = copy.copy(model)
        fovy = 2.0 * math.degrees(math.atan(0.5 * source_height / self.intrinsics.f))
        wider.cam_fovy[camera_id(model, camera)] = fovy
        self._eye = EyeRenderer(wider, source_width, source_height, camera, cull=cull)
        source = self._eye.intrinsics
        source_K = np.array(
            [[source.f, 0.0, source.cx - 0.5], [0.0, source.f, source.cy - 0.5], [0, 0, 1.0]]
        )
        maps = distortion_maps(
            self.lens.K_opencv,
            np.array(self.lens.distortion),
            self.lens.size,
            source_K,
            (source_width, source_height),
        )
        # Fixed-point maps (OpenCV converts float maps to these on every call anyway);
        # nearest-neighbour maps round to the nearest source pixel instead of flooring.
        self._map1, self._map2 = cv2.convertMaps(
            maps.map_x,
            maps.map_y,
            cv2.CV_16SC2,
            nninterpolation=self.interpolation == cv2.INTER_NEAREST,
        )
        self._source = np.empty(self._eye.shape, dtype=np.uint8)

    @property
    def shape(self) -> tuple[int, int, int]:
        """Shape ``(height, width, 3)`` of the rendered (distorted) images."""
        return (self.height, self.width, 3)

    @property
    def source_shape(self) -> tuple[int, int, int]:
        """Shape of the wider ideal render."""
        return self._eye.shape

    @property
    def closed(self) -> bool:
        return self._eye.closed

    def render(
        self, data: mujoco.MjData, *, out: np.ndarray | None = None, camlight: bool = True
    ) -> np.ndarray:
        """The distorted RGB image of ``data`` (arguments as
        :meth:`EyeRenderer.render`): a ``(height, width, 3)`` uint8 array, ``out``
        itself when given."""
        if out is not None and (
            out.shape != self.shape or out.dtype != np.uint8 or not out.flags.c_contiguous
        ):
            raise ValueError(
                f"out must be a C-contiguous uint8 array of shape {self.shape}, "
                f"got {out.dtype} {out.shape}"
            )
        source = self._eye.render(data, out=self._source, camlight=camlight)
        if out is None:
            out = np.empty(self.shape, dtype=np.uint8)
        cv2.remap(
            source,
            self._map1,
            self._map2,
            self.interpolation,
            dst=out,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=0,
        )
        return out

    def close(self) -> None:
        """Free the OpenGL context. Safe to call more than once."""
        self._eye.close()

    def __enter__(self) -> DistortedRenderer:
        return self

    def __exit__(self, exc_type, exc_value, traceback) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "closed" if self.closed else "open"
        return (
            f"DistortedRenderer(camera={self._eye.camera!r}, {self.width}x{self.height}, "
            f"distortion={list(self.lens.distortion)}, {state})"
        )
