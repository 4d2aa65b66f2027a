"""What the wall-clock loop reads a camera through: the newest frame and its time.

A :class:`CameraSource` delivers frames on its own schedule (a camera's frame rate, a
render thread) or when asked (a triggered camera); the loop takes the newest one each
control period (:meth:`CameraSource.latest`) and compares its :attr:`Frame.index` with
the last one it used: the same index means no new frame. Frames are stamped with their
capture time on the loop's clock (:mod:`qp_servo.live.clock`), which becomes the law's
time (:attr:`~qp_servo.laws.base.Observation.time_s`).

Two sources: :class:`~qp_servo.live.opencv_camera.OpenCVCamera` (any OpenCV
``VideoCapture``: a device, a file, a URL) and
:class:`~qp_servo.live.rendered_eye.RenderedEye` (the scene rendered at the robot's
measured joints: bring-up and tests).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ..camera import CameraIntrinsics


@dataclass(frozen=True)
class FrameTruth:
    """Ground truth of a rendered frame (metrics and recordings only, never the law).

    Attributes:
        target_position: The target's centre, world frame (3,), m.
        target_rotation: Its orientation, world-from-target (3, 3).
        camera_rotation: World-from-optical rotation (3, 3) when it was taken.
        camera_position: The optical centre (3,), m.
    """

    target_position: np.ndarray
    target_rotation: np.ndarray
    camera_rotation: np.ndarray
    camera_position: np.ndarray


@dataclass(frozen=True)
class Frame:
    """One camera frame.

    Attributes:
        image: RGB uint8 (H, W, 3), an ideal pinhole image of :attr:`CameraSource.intrinsics`
            (undistorted by the source if its lens distorts).
        time_s: Capture time on the loop's clock, s.
        index: Sequence number, from 0, one more for each new frame.
        q: The joints when it was taken (n,), rad, when the source knows them (a
            rendered eye); None: the loop interpolates its joint readings.
        truth: Ground truth, when the source knows it (a rendered eye), else None.
    """

    image: np.ndarray
    time_s: float
    index: int
    q: np.ndarray | None = None
    truth: FrameTruth | None = None


@runtime_checkable
class CameraSource(Protocol):
    """A camera the loop reads (see the module docstring).

    Attributes:
        intrinsics: The pinhole model of the frames it delivers (px).
    """

    intrinsics: CameraIntrinsics

    def start(self, t0: float) -> None:
        """Deliver frames from now on; ``t0`` is the run's time origin on the loop's
        clock (a rendered target's trajectory starts then)."""
        ...

    def latest(self) -> Frame | None:
        """The newest frame, or None if none has come yet.

        Raises:
            CameraError: The source failed (its stream broke, its render thread died).
        """
        ...

    def close(self) -> None:
        """Stop capturing and release the device or renderer (idempotent); joins the
        source's threads."""
        ...
