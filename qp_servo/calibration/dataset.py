r"""A calibration folder: the images, and ``poses.json`` with the robot's pose at each.

A folder holds the camera's images (PNG, JPEG, BMP or TIFF; any names) and, for a
hand-eye calibration, ``poses.json``::

    {
      "parent": "flange",
      "base": "base",
      "board": {"squares_x": 12, "squares_y": 9, "square_length_m": 0.02,
                "marker_length_m": 0.015, "dictionary": "DICT_5X5_100",
                "legacy_pattern": false},
      "views": [
        {"image": "view_000.png",
         "base_T_parent": [[r11, r12, r13, tx], [r21, r22, r23, ty],
                           [r31, r32, r33, tz], [0, 0, 0, 1]]},
        ...
      ]
    }

``base_T_parent`` is the pose of the ``parent`` frame (the flange, or the body that
carries the camera) in the robot's ``base`` frame when the image was taken: a 4x4
row-major homogeneous matrix, metres (:math:`p_{base} = R\,p_{parent} + t`); for a
Franka arm, libfranka's ``O_T_EE`` with the end effector set to the flange (its
16 values are column-major: transpose them). ``board`` is optional (the board the
images show: :class:`~qp_servo.calibration.board.CalibrationBoard`'s fields). The
simulated acquisition (``qp-servo calibrate collect``) writes this file; so can a
real arm's driver. Every malformed file raises
:class:`~qp_servo.calibration.errors.CalibrationError` with one line naming the file
and the field.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np

from ..json_files import dumps
from .board import CalibrationBoard
from .errors import CalibrationError
from .transforms import check_pose

#: The poses file's name in a calibration folder.
POSES_FILE = "poses.json"
#: Image suffixes a folder's images may have (any case).
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


@dataclass(frozen=True)
class View:
    """One image and the robot's pose when it was taken.

    Attributes:
        image: The image's file name, relative to the folder.
        base_T_parent: 4x4, the parent frame to the base frame, m.
    """

    image: str
    base_T_parent: np.ndarray


@dataclass(frozen=True)
class Poses:
    """What ``poses.json`` holds.

    Attributes:
        parent: The frame the camera is mounted on (e.g. ``"flange"``).
        base: The robot's fixed frame the poses are in.
        views: The views, in order.
        board: The board the images show, if the file says.
    """

    parent: str
    base: str
    views: tuple[View, ...]
    board: CalibrationBoard | None = None


def image_files(folder: str | Path) -> list[Path]:
    """The images of a folder, sorted by name.

    Raises:
        CalibrationError: Not a folder, or no image in it.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise CalibrationError(f"{folder} is not a folder")
    images = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not images:
        raise CalibrationError(f"no image in {folder} (looked for {', '.join(IMAGE_SUFFIXES)})")
    return images


def read_image(path: str | Path) -> np.ndarray:
    """An image as uint8: grey (H, W), or RGB (H, W, 3) for a colour file.

    Raises:
        CalibrationError: Missing or unreadable.
    """
    path = Path(path)
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED) if path.is_file() else None
    if image is None:
        raise CalibrationError(f"image {path}: cannot be read")
    if image.dtype != np.uint8:
        raise CalibrationError(f"image {path}: 8-bit images only, got {image.dtype}")
    if image.ndim == 3 and image.shape[2] == 4:
        return cv2.cvtColor(image, cv2.COLOR_BGRA2RGB)
    if image.ndim == 3:
        return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)
    return image


def write_image(path: str | Path, image: np.ndarray) -> None:
    """Write a uint8 grey or RGB image (PNG for a ``.png`` name: lossless).

    Raises:
        CalibrationError: The file cannot be written.
    """
    path = Path(path)
    array = np.asarray(image)
    if array.ndim == 3:
        array = cv2.cvtColor(array, cv2.COLOR_RGB2BGR)
    if not cv2.imwrite(str(path), array):
        raise CalibrationError(f"image {path}: cannot be written")


def save_poses(
    path: str | Path,
    parent: str,
    base: str,
    views: Sequence[View],
    board: CalibrationBoard | None = None,
) -> None:
    """Write ``poses.json`` (the module docstring's format)."""
    path = Path(path)
    data: dict = {"parent": parent, "base": base}
    if board is not None:
        data["board"] = asdict(board)
    data["views"] = [
        {
            "image": view.image,
            "base_T_parent": [
                [float(x) for x in row] for row in check_pose(view.base_T_parent, view.image)
            ],
        }
        for view in views
    ]
    try:
        path.write_text(dumps(data, indent=1) + "\n", encoding="utf-8")
    except OSError as error:
        raise CalibrationError(f"poses file {path}: cannot be written ({error.strerror})") from None


def _name(data: dict, key: str, path: Path) -> str:
    value = data.get(key)
    if not isinstance(value, str) or not value:
        raise CalibrationError(
            f"poses file {path}: field {key!r} must be a non-empty string, got {value!r}"
        )
    return value


def _board(value: object, path: Path) -> CalibrationBoard | None:
    if value is None:
        return None
    if not isinstance(value, dict):
        raise CalibrationError(f"poses file {path}: field 'board' must be an object")
    try:
        return CalibrationBoard(**value)
    except TypeError as error:
        raise CalibrationError(f"poses file {path}: field 'board': {error}") from None
    except CalibrationError as error:
        raise CalibrationError(f"poses file {path}: field 'board': {error}") from None


def load_poses(path: str | Path) -> Poses:
    """Read ``poses.json`` (the module docstring's format).

    Raises:
        CalibrationError: Missing, not JSON, or a field missing or malformed (one line
            naming the file and the field).
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise CalibrationError(f"poses file {path}: cannot be read ({error.strerror})") from None
    except UnicodeDecodeError as error:
        raise CalibrationError(
            f"poses file {path}: not UTF-8 text (byte {error.start}); save it as UTF-8"
        ) from None
    except json.JSONDecodeError as error:
        raise CalibrationError(
            f"poses file {path}: not valid JSON (line {error.lineno}: {error.msg})"
        ) from None
    if not isinstance(data, dict):
        raise CalibrationError(f"poses file {path}: must hold a JSON object")
    parent, base = _name(data, "parent", path), _name(data, "base", path)
    board = _board(data.get("board"), path)
    entries = data.get("views")
    if not isinstance(entries, list) or not entries:
        raise CalibrationError(f"poses file {path}: field 'views' must be a non-empty list")
    views = []
    for i, entry in enumerate(entries):
        if not isinstance(entry, dict):
            raise CalibrationError(f"poses file {path}: views[{i}] must be an object")
        image = entry.get("image")
        if not isinstance(image, str) or not image:
            raise CalibrationError(f"poses file {path}: views[{i}].image must be a file name")
        try:
            matrix = np.asarray(entry.get("base_T_parent"), dtype=np.float64)
            pose = check_pose(matrix, f"views[{i}].base_T_parent")
        except (TypeError, ValueError):
            raise CalibrationError(
                f"poses file {path}: views[{i}].base_T_parent must be a 4x4 list of numbers"
            ) from None
        except CalibrationError as error:
            raise CalibrationError(f"poses file {path}: {error}") from None
        views.append(View(image, pose))
    names = [v.image for v in views]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise CalibrationError(f"poses file {path}: image {twice[0]} is listed twice")
    return Poses(parent, base, tuple(views), board)
