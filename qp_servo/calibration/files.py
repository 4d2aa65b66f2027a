r"""Calibration files: intrinsics (JSON, and OpenCV's YAML) and the camera mount (JSON).

**Intrinsics JSON** (written by :func:`save_intrinsics`, read by :func:`load_intrinsics`)::

    {
      "pixel_origin": "corner",
      "width": 640, "height": 480,
      "fx": 620.1, "fy": 615.0, "cx": 322.8, "cy": 239.2,
      "distortion_model": "opencv",
      "distortion": [-0.25, 0.08, 0.001, -0.0005, 0.0],
      "rms_px": 0.07
    }

``fx, fy, cx, cy`` are px; ``cx, cy`` are in **qp_servo's pixel convention**
(``"pixel_origin": "corner"``: the origin is the top-left corner of the top-left pixel,
whose centre is at (0.5, 0.5)), so they drop into the project's camera model as they
are. A file may instead say ``"pixel_origin": "centre"`` (OpenCV's convention,
pixel centres at integers); the field is required, because the two differ by 0.5 px.
``distortion`` is OpenCV's ``[k1, k2, p1, p2, k3]`` (4 values: ``k3 = 0``); ``rms_px``
may be ``null`` or absent.

**OpenCV YAML** (:func:`load_opencv_yaml`, :func:`save_opencv_yaml`): the nodes OpenCV's
calibration sample writes through ``cv2.FileStorage``: ``camera_matrix`` (3x3),
``distortion_coefficients`` (4 or 5, or more with zero extra terms), ``image_width``,
``image_height``, and optionally ``avg_reprojection_error``. Its ``K`` is in OpenCV's
convention.

**In memory**, an :class:`IntrinsicsRecord`'s ``K`` is always in OpenCV's convention, as
every function of :mod:`qp_servo.calibration` takes it: the JSON reader subtracts 0.5
from a ``"corner"`` file's principal point and the writer adds it back;
:attr:`IntrinsicsRecord.K_qp_servo` gives qp_servo's.

**Mount JSON** (:func:`save_mount`, :func:`load_mount`): the camera's **optical frame**
(:math:`x` right, :math:`y` down, :math:`z` forward) in a parent frame (the flange, a
MuJoCo body...)::

    {"parent": "flange", "camera_frame": "optical",
     "translation_m": [0.03, -0.05, 0.08], "quaternion_wxyz": [w, x, y, z]}

i.e. ``parent_T_camera``: :math:`p_{parent} = R(q)\,p_{camera} + t`. The quaternion is
scalar-first (MuJoCo's order) and normalised on reading; a norm off 1 by more than
:data:`QUATERNION_NORM_TOLERANCE` is refused. A MuJoCo camera looks along its
:math:`-z` with :math:`y` up, so a MuJoCo camera frame for this mount is
:math:`R_{mujoco} = R_{optical}\,\operatorname{diag}(1, -1, -1)` (the same matrix
both ways).

Every malformed file raises :class:`~qp_servo.calibration.errors.CalibrationError` with
one line naming the file and the field; so does a file that is not UTF-8, and one that
is well formed but describes no real camera or mount (:mod:`.plausible`: a principal
point outside the image, an absurd focal length or aspect, a distortion that folds the
image; a mount in ``world`` or ``target``, or more than 2 m from its parent). Every
command that reads these files reads them here, so each gets the same refusals.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from ..json_files import dumps
from .camera_matrix import (
    PIXEL_CENTRE_OFFSET,
    camera_matrix,
    check_camera_matrix,
    check_distortion,
    check_image_size,
    to_qp_servo_camera_matrix,
)
from .errors import CalibrationError
from .plausible import check_intrinsics, check_mount
from .transforms import check_pose, pose

#: The values of ``"pixel_origin"`` and the offset from OpenCV's convention they mean.
PIXEL_ORIGINS = {"corner": PIXEL_CENTRE_OFFSET, "centre": 0.0, "center": 0.0}
#: Largest accepted :math:`|\,\|q\| - 1|` of a mount file's quaternion (four decimals
#: per component leave ~1e-4).
QUATERNION_NORM_TOLERANCE = 1e-3


@dataclass(frozen=True)
class IntrinsicsRecord:
    """What an intrinsics file holds.

    Attributes:
        K: 3x3 camera matrix, px, **OpenCV's convention** (pixel centres at integers).
        distortion: (5,) ``(k1, k2, p1, p2, k3)``.
        image_size: ``(width, height)``, px.
        rms_px: The calibration's RMS reprojection error, px, if the file has it.
    """

    K: np.ndarray
    distortion: np.ndarray
    image_size: tuple[int, int]
    rms_px: float | None = None

    @property
    def K_qp_servo(self) -> np.ndarray:
        """``K`` in qp_servo's convention (principal point + 0.5 px)."""
        return to_qp_servo_camera_matrix(self.K)


@dataclass(frozen=True)
class MountRecord:
    """What a mount file holds.

    Attributes:
        parent: Name of the parent frame.
        parent_T_camera: 4x4, the optical frame to the parent frame, m.
    """

    parent: str
    parent_T_camera: np.ndarray


def _read_json(path: Path, what: str) -> dict:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise CalibrationError(f"{what} file {path}: cannot be read ({error.strerror})") from None
    except UnicodeDecodeError as error:
        raise CalibrationError(
            f"{what} file {path}: not UTF-8 text (byte {error.start}); save it as UTF-8"
        ) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise CalibrationError(
            f"{what} file {path}: not valid JSON (line {error.lineno}, column {error.colno}: "
            f"{error.msg})"
        ) from None
    if not isinstance(data, dict):
        raise CalibrationError(
            f"{what} file {path}: must hold a JSON object, got {type(data).__name__}"
        )
    return data


def _write_json(path: Path, data: dict, what: str) -> None:
    try:
        path.write_text(dumps(data, indent=2) + "\n", encoding="utf-8")
    except OSError as error:
        raise CalibrationError(
            f"{what} file {path}: cannot be written ({error.strerror})"
        ) from None


def _field(data: dict, key: str, path: Path, what: str) -> object:
    if key not in data:
        raise CalibrationError(f"{what} file {path}: missing field {key!r}")
    return data[key]


def _number(value: object, key: str, path: Path, what: str, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise CalibrationError(
            f"{what} file {path}: field {key!r} must be a finite number, got {value!r}"
        )
    if positive and value <= 0:
        raise CalibrationError(f"{what} file {path}: field {key!r} must be positive, got {value!r}")
    return float(value)


def _integer(value: object, key: str, path: Path, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
        raise CalibrationError(
            f"{what} file {path}: field {key!r} must be a positive integer, got {value!r}"
        )
    return value


def _numbers(value: object, key: str, path: Path, what: str, sizes: tuple[int, ...]) -> np.ndarray:
    if not isinstance(value, list) or len(value) not in sizes:
        counts = " or ".join(str(s) for s in sizes)
        raise CalibrationError(
            f"{what} file {path}: field {key!r} must be a list of {counts} numbers, got {value!r}"
        )
    return np.array([_number(v, f"{key}[{i}]", path, what) for i, v in enumerate(value)])


def save_intrinsics(
    path: str | Path,
    K: np.ndarray,
    distortion: np.ndarray | None,
    image_size: tuple[int, int],
    rms_px: float | None = None,
) -> None:
    """Write an intrinsics JSON file (format in the module docstring).

    Args:
        path: The file to write.
        K: 3x3 camera matrix, px, **OpenCV's convention** (as
            :func:`~qp_servo.calibration.calibrate_intrinsics` returns it); the file
            gets qp_servo's (``cx + 0.5``, ``cy + 0.5``).
        distortion: (5,) ``(k1, k2, p1, p2, k3)``, ``None`` for none.
        image_size: ``(width, height)``, px.
        rms_px: The calibration's RMS reprojection error, px.
    """
    path = Path(path)
    K_qp = to_qp_servo_camera_matrix(K)
    width, height = check_image_size(image_size)
    data = {
        "pixel_origin": "corner",
        "width": width,
        "height": height,
        "fx": float(K_qp[0, 0]),
        "fy": float(K_qp[1, 1]),
        "cx": float(K_qp[0, 2]),
        "cy": float(K_qp[1, 2]),
        "distortion_model": "opencv",
        "distortion": [float(v) for v in check_distortion(distortion)],
        "rms_px": None if rms_px is None else float(rms_px),
    }
    _write_json(path, data, "intrinsics")


def load_intrinsics(path: str | Path) -> IntrinsicsRecord:
    """Read an intrinsics JSON file (format in the module docstring).

    Returns:
        The record, its ``K`` in **OpenCV's convention**.

    Raises:
        CalibrationError: Unreadable, not JSON, or a field missing or malformed (one
            line naming the file and the field).
    """
    path = Path(path)
    what = "intrinsics"
    data = _read_json(path, what)
    origin = _field(data, "pixel_origin", path, what)
    if origin not in PIXEL_ORIGINS:
        raise CalibrationError(
            f"{what} file {path}: field 'pixel_origin' must be 'corner' (qp_servo) or "
            f"'centre' (OpenCV), got {origin!r}"
        )
    width = _integer(_field(data, "width", path, what), "width", path, what)
    height = _integer(_field(data, "height", path, what), "height", path, what)
    fx, fy = (
        _number(_field(data, k, path, what), k, path, what, positive=True) for k in ("fx", "fy")
    )
    cx, cy = (_number(_field(data, k, path, what), k, path, what) for k in ("cx", "cy"))
    model = data.get("distortion_model", "opencv")
    if model != "opencv":
        raise CalibrationError(
            f"{what} file {path}: field 'distortion_model' must be 'opencv', got {model!r}"
        )
    distortion = _numbers(_field(data, "distortion", path, what), "distortion", path, what, (4, 5))
    rms = data.get("rms_px")
    rms_px = None if rms is None else _number(rms, "rms_px", path, what)
    offset = PIXEL_ORIGINS[origin]
    K = camera_matrix(fx, fy, cx - offset, cy - offset)
    distortion = check_distortion(distortion)
    try:
        check_intrinsics(K, distortion, (width, height), offset)
    except CalibrationError as error:
        raise CalibrationError(f"{what} file {path}: {error}") from None
    return IntrinsicsRecord(K=K, distortion=distortion, image_size=(width, height), rms_px=rms_px)


def save_opencv_yaml(
    path: str | Path,
    K: np.ndarray,
    distortion: np.ndarray | None,
    image_size: tuple[int, int],
    rms_px: float | None = None,
) -> None:
    """Write OpenCV's calibration YAML (``cv2.FileStorage``; the nodes of the module
    docstring), ``K`` in OpenCV's convention as given."""
    path = Path(path)
    K = check_camera_matrix(K)
    width, height = check_image_size(image_size)
    storage = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    if not storage.isOpened():
        raise CalibrationError(f"OpenCV YAML file {path}: cannot be written")
    storage.write("image_width", width)
    storage.write("image_height", height)
    storage.write("camera_matrix", K)
    storage.write("distortion_coefficients", check_distortion(distortion).reshape(5, 1))
    if rms_px is not None:
        storage.write("avg_reprojection_error", float(rms_px))
    storage.release()


def _yaml_matrix(storage: cv2.FileStorage, key: str, path: Path) -> np.ndarray:
    node = storage.getNode(key)
    if node.isNone():
        raise CalibrationError(f"OpenCV YAML file {path}: missing node {key!r}")
    if not node.isMap():
        raise CalibrationError(f"OpenCV YAML file {path}: node {key!r} must be an !!opencv-matrix")
    try:
        matrix = node.mat()
    except cv2.error:
        matrix = None
    if matrix is None:
        raise CalibrationError(f"OpenCV YAML file {path}: node {key!r} must be an !!opencv-matrix")
    return np.asarray(matrix, dtype=np.float64)


def _yaml_integer(storage: cv2.FileStorage, key: str, path: Path) -> int:
    node = storage.getNode(key)
    if node.isNone():
        raise CalibrationError(f"OpenCV YAML file {path}: missing node {key!r}")
    if not node.isInt() or node.real() <= 0:
        raise CalibrationError(f"OpenCV YAML file {path}: node {key!r} must be a positive integer")
    return int(node.real())


def load_opencv_yaml(path: str | Path) -> IntrinsicsRecord:
    """Read OpenCV's calibration YAML (or XML): ``camera_matrix``,
    ``distortion_coefficients``, ``image_width``, ``image_height`` and, if present,
    ``avg_reprojection_error``.

    Returns:
        The record, its ``K`` in OpenCV's convention (as the file has it).

    Raises:
        CalibrationError: Unreadable or unparsable, or a node missing or malformed.
    """
    path = Path(path)
    if not path.is_file():
        raise CalibrationError(f"OpenCV YAML file {path}: cannot be read (no such file)")
    try:
        storage = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError):
        # OpenCV 5 raises SystemError (wrapping cv2.error) on a file it cannot parse.
        raise CalibrationError(
            f"OpenCV YAML file {path}: cv2.FileStorage cannot parse it"
        ) from None
    if not storage.isOpened():
        raise CalibrationError(f"OpenCV YAML file {path}: cv2.FileStorage cannot open it")
    try:
        K = _yaml_matrix(storage, "camera_matrix", path)
        dist = _yaml_matrix(storage, "distortion_coefficients", path)
        width = _yaml_integer(storage, "image_width", path)
        height = _yaml_integer(storage, "image_height", path)
        rms_node = storage.getNode("avg_reprojection_error")
        rms_px = None if rms_node.isNone() else float(rms_node.real())
    finally:
        storage.release()
    try:
        K = check_camera_matrix(K, "camera_matrix")
        dist = check_distortion(dist, "distortion_coefficients")
        check_intrinsics(K, dist, (width, height))
    except CalibrationError as error:
        raise CalibrationError(f"OpenCV YAML file {path}: {error}") from None
    return IntrinsicsRecord(K=K, distortion=dist, image_size=(width, height), rms_px=rms_px)


def save_mount(path: str | Path, parent: str, parent_T_camera: np.ndarray) -> None:
    """Write a mount JSON file: the optical frame's pose in ``parent`` (format in the
    module docstring).

    Args:
        path: The file to write.
        parent: Name of the parent frame (e.g. ``"flange"``, a MuJoCo body name).
        parent_T_camera: 4x4, the optical frame to the parent frame, m (e.g.
            :attr:`~qp_servo.calibration.HandEyeResult.flange_T_camera`).
    """
    path = Path(path)
    if not isinstance(parent, str) or not parent:
        raise CalibrationError(f"mount file {path}: the parent frame needs a name")
    matrix = check_pose(parent_T_camera, "parent_T_camera")
    try:
        check_mount(parent, matrix)
    except CalibrationError as error:
        raise CalibrationError(f"mount file {path}: {error}") from None
    quaternion = Rotation.from_matrix(matrix[:3, :3]).as_quat(scalar_first=True)
    if quaternion[0] < 0:
        quaternion = -quaternion  # The same rotation; w >= 0 reads better.
    data = {
        "parent": parent,
        "camera_frame": "optical",
        "translation_m": [float(v) for v in matrix[:3, 3]],
        "quaternion_wxyz": [float(v) for v in quaternion],
    }
    _write_json(path, data, "mount")


def load_mount(path: str | Path) -> MountRecord:
    """Read a mount JSON file (format in the module docstring).

    Returns:
        The parent frame's name and ``parent_T_camera`` (optical frame), 4x4, m.

    Raises:
        CalibrationError: Unreadable, not JSON, or a field missing or malformed.
    """
    path = Path(path)
    what = "mount"
    data = _read_json(path, what)
    parent = _field(data, "parent", path, what)
    if not isinstance(parent, str) or not parent:
        raise CalibrationError(
            f"{what} file {path}: field 'parent' must be a non-empty string, got {parent!r}"
        )
    frame = data.get("camera_frame", "optical")
    if frame != "optical":
        raise CalibrationError(
            f"{what} file {path}: field 'camera_frame' must be 'optical' (x right, y down, "
            f"z forward), got {frame!r}"
        )
    translation = _numbers(
        _field(data, "translation_m", path, what), "translation_m", path, what, (3,)
    )
    quaternion = _numbers(
        _field(data, "quaternion_wxyz", path, what), "quaternion_wxyz", path, what, (4,)
    )
    norm = float(np.linalg.norm(quaternion))
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise CalibrationError(
            f"{what} file {path}: field 'quaternion_wxyz' must be a unit quaternion, "
            f"got norm {norm:.6g}"
        )
    rotation = Rotation.from_quat(quaternion / norm, scalar_first=True).as_matrix()
    parent_T_camera = pose(rotation, translation)
    try:
        check_mount(parent, parent_T_camera)
    except CalibrationError as error:
        raise CalibrationError(f"{what} file {path}: {error}") from None
    return MountRecord(parent=parent, parent_T_camera=parent_T_camera)
