r"""Rigid transforms as 4x4 homogeneous matrices, the only pose type of this package.

A pose ``a_T_b`` maps points from frame *b* to frame *a*:
:math:`p_a = R\,p_b + t`, with ``a_T_b[:3, :3] = R`` and ``a_T_b[:3, 3] = t`` in metres.
Composition reads left to right: ``a_T_c = a_T_b @ b_T_c``. Rotations go through
:class:`scipy.spatial.transform.Rotation` (exp/log, means, quaternions), not hand-written
formulas.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from .errors import CalibrationError

#: Largest accepted :math:`\max|R^T R - I|` and :math:`|\det R - 1|` of a pose's rotation.
#: Poses computed in double precision are orthonormal to ~1e-12; 1e-6 accepts poses
#: that went through float32 or a file with 7 significant digits.
ORTHONORMAL_TOLERANCE = 1e-6


def pose(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """The 4x4 pose of a rotation (3x3 matrix or rotation vector (3,), rad) and a
    translation (3,), m."""
    rotation = np.asarray(rotation, dtype=np.float64)
    if rotation.shape == (3,) or rotation.shape == (3, 1):
        rotation = cv2.Rodrigues(rotation.reshape(3, 1))[0]
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = np.asarray(translation, dtype=np.float64).reshape(3)
    return out


def invert(a_T_b: np.ndarray) -> np.ndarray:
    r"""``b_T_a``: :math:`(R, t)^{-1} = (R^T, -R^T t)`."""
    rotation = a_T_b[:3, :3]
    out = np.eye(4)
    out[:3, :3] = rotation.T
    out[:3, 3] = -rotation.T @ a_T_b[:3, 3]
    return out


def rotation_angles_deg(rotations: np.ndarray) -> np.ndarray:
    r"""The angles of a stack of rotation matrices (N, 3, 3), deg, in [0, 180]:
    :math:`\theta = \|\log R\|` (robust near 0 and 180 deg, unlike
    :math:`\arccos((\operatorname{tr} R - 1)/2)`); one scipy call for the stack."""
    rotvecs = Rotation.from_matrix(np.asarray(rotations).reshape(-1, 3, 3)).as_rotvec()
    return np.rad2deg(np.linalg.norm(rotvecs, axis=1))


def rotation_angle_deg(rotation: np.ndarray) -> float:
    """The angle of one rotation matrix, deg (:func:`rotation_angles_deg`)."""
    return float(rotation_angles_deg(rotation)[0])


def differences(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    r"""How far poses ``b`` (N, 4, 4) are from poses ``a`` (N, 4, 4): (N, 2), the
    translation distances :math:`\|t_a - t_b\|` in mm and the rotation angles of
    :math:`R_a^T R_b` in deg."""
    a = np.asarray(a).reshape(-1, 4, 4)
    b = np.asarray(b).reshape(-1, 4, 4)
    translation_mm = 1000.0 * np.linalg.norm(a[:, :3, 3] - b[:, :3, 3], axis=1)
    relative = np.einsum("nji,njk->nik", a[:, :3, :3], b[:, :3, :3])
    return np.column_stack([translation_mm, rotation_angles_deg(relative)])


def difference(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """How far pose ``b`` is from pose ``a``: (mm, deg) (:func:`differences`)."""
    translation_mm, angle_deg = differences(a, b)[0]
    return float(translation_mm), float(angle_deg)


def check_pose(value: object, name: str) -> np.ndarray:
    """``value`` as a float64 4x4 rigid transform, or :class:`CalibrationError` naming
    ``name`` (e.g. ``"base_T_flange[3]"``).

    A rigid transform is finite, has the last row ``[0, 0, 0, 1]`` and an orthonormal,
    right-handed rotation within :data:`ORTHONORMAL_TOLERANCE`.
    """
    matrix = np.asarray(value, dtype=np.float64)
    if matrix.shape != (4, 4):
        raise CalibrationError(f"{name} must be a 4x4 homogeneous matrix, got shape {matrix.shape}")
    if not np.all(np.isfinite(matrix)):
        raise CalibrationError(f"{name} has non-finite entries")
    if not np.allclose(matrix[3], [0.0, 0.0, 0.0, 1.0], atol=ORTHONORMAL_TOLERANCE):
        raise CalibrationError(f"{name} must have the last row [0, 0, 0, 1], got {matrix[3]}")
    rotation = matrix[:3, :3]
    gap = float(np.max(np.abs(rotation.T @ rotation - np.eye(3))))
    if gap > ORTHONORMAL_TOLERANCE or abs(np.linalg.det(rotation) - 1.0) > ORTHONORMAL_TOLERANCE:
        raise CalibrationError(
            f"{name} is not a rigid transform: its rotation is not orthonormal and "
            f"right-handed (max |R^T R - I| = {gap:.2g})"
        )
    return matrix


def check_poses(values: Sequence[object], name: str) -> list[np.ndarray]:
    """Every pose of a list through :func:`check_pose`, each named ``name[i]``."""
    return [check_pose(v, f"{name}[{i}]") for i, v in enumerate(values)]


def mean_pose(poses: Sequence[np.ndarray]) -> np.ndarray:
    """The mean of poses: the arithmetic mean of the translations and the chordal L2
    mean of the rotations (:meth:`scipy.spatial.transform.Rotation.mean`)."""
    rotations = Rotation.from_matrix(np.stack([p[:3, :3] for p in poses]))
    return pose(rotations.mean().as_matrix(), np.mean([p[:3, 3] for p in poses], axis=0))
