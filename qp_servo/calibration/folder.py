r"""Calibrating from a folder (:mod:`.dataset`): the intrinsics from its images, the
hand-eye mount from its images and ``poses.json``. What ``qp-servo calibrate
intrinsics`` and ``qp-servo calibrate hand-eye`` run.

:func:`folder_intrinsics` detects the board in every image (:func:`~.detection.
detect_board`) and runs :func:`~.intrinsics.calibrate_intrinsics` (refusals: no board
in any image, mixed image sizes, too few usable views or corners).

:func:`folder_hand_eye` reads ``poses.json``, detects the board in each listed image,
estimates its pose through the given intrinsics (:func:`~.board_pose.
estimate_board_pose`), and runs :func:`~.hand_eye.calibrate_hand_eye` on the views
with a pose (refusals: images of another size than the intrinsics', too few usable
views, degenerate motions, inconsistent pairs, residuals beyond the bound). A view
without enough corners is skipped and named; a view whose robot pose is inconsistent
with the others is dropped and named (``result.dropped``).

Pixels in OpenCV's convention (``K`` as :func:`~.intrinsics.calibrate_intrinsics`
returns it), as the whole package.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .board import CalibrationBoard
from .board_pose import MIN_POSE_CORNERS, BoardPose, corners_collinear, estimate_board_pose
from .dataset import POSES_FILE, Poses, image_files, load_poses, read_image
from .detection import BoardDetection, detect_board
from .errors import CalibrationError
from .hand_eye import HandEyeResult, calibrate_hand_eye
from .intrinsics import IntrinsicsResult, calibrate_intrinsics


@dataclass(frozen=True)
class FolderIntrinsics:
    """:func:`folder_intrinsics`'s result.

    Attributes:
        result: The calibration.
        corners: ``{image name: corners detected}`` (0: no board found).
    """

    result: IntrinsicsResult
    corners: dict[str, int]


@dataclass(frozen=True)
class FolderHandEye:
    """:func:`folder_hand_eye`'s result.

    Attributes:
        result: The calibration.
        poses: The folder's ``poses.json``.
        used: The names of the views used, in order (without the views the
            calibration dropped as outliers: ``result.dropped``).
        board_poses: Their board poses through the intrinsics, same order.
        skipped: ``{image name: reason}`` of the views left out.
    """

    result: HandEyeResult
    poses: Poses
    used: tuple[str, ...]
    board_poses: tuple[BoardPose, ...]
    skipped: dict[str, str]


def detect_images(
    paths: list[Path], board: CalibrationBoard
) -> list[tuple[str, BoardDetection | None]]:
    """``(name, detection or None)`` of each image."""
    return [(path.name, detect_board(read_image(path), board)) for path in paths]


def folder_intrinsics(
    folder: str | Path, board: CalibrationBoard, **options: object
) -> FolderIntrinsics:
    """The intrinsics from every image of ``folder`` (module docstring).

    Args:
        folder: The calibration folder.
        board: The board the images show.
        **options: Passed to :func:`~.intrinsics.calibrate_intrinsics` (``min_views``,
            ``fix_k3``...).

    Raises:
        CalibrationError: No image; an unreadable one; or a refusal of
            :func:`~.intrinsics.calibrate_intrinsics`.
    """
    found = detect_images(image_files(folder), board)
    names = [name for name, _ in found]
    detections = [detection for _, detection in found]
    result = calibrate_intrinsics(detections, names=names, **options)  # type: ignore[arg-type]
    corners = {name: 0 if d is None else len(d) for name, d in found}
    return FolderIntrinsics(result, corners)


def folder_hand_eye(
    folder: str | Path,
    K: np.ndarray,
    distortion: np.ndarray,
    image_size: tuple[int, int],
    board: CalibrationBoard,
    **options: object,
) -> FolderHandEye:
    """The mount from ``folder``'s images and ``poses.json`` (module docstring).

    Args:
        folder: The calibration folder.
        K: 3x3 camera matrix, px, OpenCV's convention.
        distortion: ``(k1, k2, p1, p2, k3)``.
        image_size: ``(width, height)`` the intrinsics are for, px.
        board: The board the images show.
        **options: Passed to :func:`~.hand_eye.calibrate_hand_eye`.

    Raises:
        CalibrationError: No or a malformed ``poses.json``; a missing or unreadable
            image, or one of another size than ``image_size``; or a refusal of
            :func:`~.hand_eye.calibrate_hand_eye`.
    """
    folder = Path(folder)
    poses = load_poses(folder / POSES_FILE)
    flanges, boards, used, board_poses = [], [], [], []
    skipped: dict[str, str] = {}
    for view in poses.views:
        image = read_image(folder / view.image)
        size = (image.shape[1], image.shape[0])
        if size != tuple(image_size):
            raise CalibrationError(
                f"image {view.image} is {size[0]}x{size[1]} but the intrinsics are for "
                f"{image_size[0]}x{image_size[1]} images"
            )
        detection = detect_board(image, board)
        if detection is None:
            skipped[view.image] = "no board found"
            continue
        if len(detection) < MIN_POSE_CORNERS or corners_collinear(detection.object_points):
            skipped[view.image] = f"{len(detection)} corners, too few for a board pose"
            continue
        board_pose = estimate_board_pose(detection, K, distortion)
        flanges.append(view.base_T_parent)
        boards.append(board_pose.camera_T_board)
        used.append(view.image)
        board_poses.append(board_pose)
    try:
        result = calibrate_hand_eye(flanges, boards, names=used, **options)  # type: ignore[arg-type]
    except CalibrationError as error:
        if not skipped:
            raise
        raise CalibrationError(
            f"{error} ({len(skipped)} of {len(poses.views)} views skipped: "
            f"{', '.join(list(skipped)[:3])}{'...' if len(skipped) > 3 else ''})"
        ) from None
    kept = [i for i, name in enumerate(used) if name in set(result.view_names)]
    return FolderHandEye(
        result,
        poses,
        tuple(used[i] for i in kept),
        tuple(board_poses[i] for i in kept),
        skipped,
    )
