"""Finding a ChArUco board in an image: corner ids, sub-pixel image points, and the
matching object points.

:func:`detect_board` runs :class:`cv2.aruco.CharucoDetector`: ArUco markers are found
and decoded, the chessboard corners between them are predicted from the markers
(local homographies) and refined to the saddle point (``cv2.cornerSubPix``). Only
corners with an identified neighbouring marker are returned, so every image point
comes with its board corner.

Image points use **OpenCV's pixel convention** (pixel centres at integers; add
:data:`~qp_servo.calibration.camera_matrix.PIXEL_CENTRE_OFFSET` for qp_servo's).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .board import CalibrationBoard
from .errors import CalibrationError


@dataclass(frozen=True)
class BoardDetection:
    """The ChArUco corners found in one image.

    Attributes:
        ids: (N,) int32 corner ids (see :mod:`qp_servo.calibration.board`), ascending.
        image_points: (N, 2) float64 sub-pixel corner positions, px, OpenCV's
            convention, as the (possibly distorted) image shows them.
        object_points: (N, 3) float64 the same corners in the board frame, m.
        image_size: ``(width, height)`` of the image, px.
    """

    ids: np.ndarray
    image_points: np.ndarray
    object_points: np.ndarray
    image_size: tuple[int, int]

    def __len__(self) -> int:
        return int(self.ids.size)


def as_grey(image: np.ndarray) -> np.ndarray:
    """A uint8 image as grey (H, W): grey images pass through, (H, W, 3) colour images
    are converted as RGB (what MuJoCo renders; the channel order barely matters for
    a black and white board), (H, W, 4) as RGBA.

    Raises:
        CalibrationError: Not uint8, or not (H, W), (H, W, 3) or (H, W, 4).
    """
    image = np.asarray(image)
    if image.dtype != np.uint8:
        raise CalibrationError(f"the image must be uint8, got {image.dtype}")
    if image.ndim == 2:
        return image
    if image.ndim == 3 and image.shape[2] == 3:
        return cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    if image.ndim == 3 and image.shape[2] == 4:
        return cv2.cvtColor(image, cv2.COLOR_RGBA2GRAY)
    raise CalibrationError(f"the image must be (H, W), (H, W, 3) or (H, W, 4), got {image.shape}")


def detect_board(image: np.ndarray, board: CalibrationBoard | None = None) -> BoardDetection | None:
    """The board's corners in ``image``, or ``None`` if no corner is found.

    Args:
        image: uint8 grey (H, W) or RGB (H, W, 3) image, as the camera gives it
            (distorted; nothing is undistorted here).
        board: The board to look for; default :class:`CalibrationBoard()`.

    Returns:
        The detection (at least one corner), or ``None`` when no marker of the board,
        or no corner next to one, is found (wrong dictionary or board size, board out
        of view, too blurred...).

    Raises:
        CalibrationError: An image of the wrong dtype or shape.
    """
    board = CalibrationBoard() if board is None else board
    grey = as_grey(image)
    detector = cv2.aruco.CharucoDetector(board.opencv)
    corners, ids, _, _ = detector.detectBoard(grey)
    if ids is None or len(ids) == 0:
        return None
    ids = ids.reshape(-1).astype(np.int32)
    points = corners.reshape(-1, 2).astype(np.float64)
    order = np.argsort(ids)
    ids, points = ids[order], points[order]
    return BoardDetection(
        ids=ids,
        image_points=points,
        object_points=board.corner_points()[ids],
        image_size=(grey.shape[1], grey.shape[0]),
    )
