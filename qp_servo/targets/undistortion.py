"""A detector whose detections are in the law's pinhole pixels: the real camera's
detector followed by each detection's own ``undistorted(lens)``.

The laws and descriptors assume a pinhole camera (:class:`~qp_servo.camera.
CameraIntrinsics`); a real camera has a lens (:class:`~qp_servo.lens.Lens`). The
detector runs on the image as the camera gives it (distorted: a tracking detector's
region of interest stays in those pixels), and every detection is mapped to
:attr:`Lens.pinhole`'s pixels before the law sees it. The closed loop and the real-arm
loop both wrap their detector in :class:`UndistortingDetector` when the law has a
calibration.
"""

from __future__ import annotations

import numpy as np

from ..lens import Lens
from .base import Detection, Detector


class UndistortingDetector:
    """``detector``'s detections, undistorted through ``lens``.

    Args:
        detector: Finds the target in the real camera's images.
        lens: The real camera (its intrinsics and distortion, e.g.
            :meth:`Lens.load` of a calibration file).
    """

    def __init__(self, detector: Detector, lens: Lens) -> None:
        self.detector = detector
        self.lens = lens

    def __call__(self, image: np.ndarray) -> Detection | None:
        """The detection in ``image``, in :attr:`Lens.pinhole`'s pixels, or None.

        Raises:
            CalibrationError: ``image`` is not of the calibration's size.
        """
        self.lens.check_size(image.shape[1], image.shape[0])
        detection = self.detector(image)
        return None if detection is None else detection.undistorted(self.lens)

    def reset(self) -> None:
        """Forget what the wrapped detector learnt from earlier frames."""
        self.detector.reset()
