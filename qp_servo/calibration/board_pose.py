r"""The board's pose in the camera from one detection (``cv2.solvePnP``).

``camera_T_board`` maps board-frame points (m) to the camera's **optical frame**
(:math:`x` right, :math:`y` down, :math:`z` forward, m): :math:`p_c = R\,p_b + t`. It
minimises the reprojection error of the detected corners through the distorted
camera, :math:`\sum_k \|\pi(K, d, R X_k + t) - u_k\|^2`: IPPE (the planar closed form)
gives the start, Levenberg-Marquardt (``cv2.solvePnPRefineLM``) the optimum.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .camera_matrix import check_camera_matrix, check_distortion
from .detection import BoardDetection
from .errors import CalibrationError
from .transforms import pose

#: Fewest corners :func:`estimate_board_pose` accepts: 4 non-collinear points fix a
#: plane's pose; 6 leave a residual to judge it by.
MIN_POSE_CORNERS = 6


def corners_collinear(object_points: np.ndarray, tolerance_m: float = 1e-6) -> bool:
    """Whether board points (N, 3) lie on one line (or are fewer than 3): the second
    singular value of the centred points below ``tolerance_m``. Such a view fixes no
    plane pose and no homography."""
    points = np.asarray(object_points, dtype=np.float64)[:, :2]
    if len(points) < 3:
        return True
    singular = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
    return bool(singular[1] < tolerance_m * np.sqrt(len(points)))


@dataclass(frozen=True)
class BoardPose:
    """The board's pose in one view.

    Attributes:
        camera_T_board: 4x4, board frame to optical frame, m.
        rms_px: RMS reprojection error of the corners at that pose, px.
        errors_px: (N,) each corner's reprojection error, px.
    """

    camera_T_board: np.ndarray
    rms_px: float
    errors_px: np.ndarray


def estimate_board_pose(
    detection: BoardDetection, K: np.ndarray, dist: np.ndarray | None
) -> BoardPose:
    """``camera_T_board`` of one detection, given the camera's intrinsics.

    Args:
        detection: Corners of one image (:func:`~qp_servo.calibration.detect_board`).
        K: 3x3 camera matrix, px, OpenCV's convention.
        dist: (5,) ``(k1, k2, p1, p2, k3)`` of the image the corners come from
            (``None``: an ideal pinhole image).

    Returns:
        The pose and its reprojection errors.

    Raises:
        CalibrationError: Fewer than :data:`MIN_POSE_CORNERS` corners, or collinear
            corners.
    """
    K = check_camera_matrix(K)
    dist = check_distortion(dist)
    if len(detection) < MIN_POSE_CORNERS:
        raise CalibrationError(
            f"a board pose needs at least {MIN_POSE_CORNERS} corners, got {len(detection)}"
        )
    if corners_collinear(detection.object_points):
        raise CalibrationError("the detected corners lie on one line: no board pose")
    objects = detection.object_points.reshape(-1, 1, 3)
    images = detection.image_points.reshape(-1, 1, 2)
    found, rvec, tvec = cv2.solvePnP(objects, images, K, dist, flags=cv2.SOLVEPNP_IPPE)
    if not found:
        raise CalibrationError("cv2.solvePnP found no board pose for this detection")
    rvec, tvec = cv2.solvePnPRefineLM(objects, images, K, dist, rvec, tvec)
    projected, _ = cv2.projectPoints(objects, rvec, tvec, K, dist)
    errors = np.linalg.norm(projected.reshape(-1, 2) - detection.image_points, axis=1)
    return BoardPose(
        camera_T_board=pose(rvec, tvec),
        rms_px=float(np.sqrt(np.mean(errors**2))),
        errors_px=errors,
    )
