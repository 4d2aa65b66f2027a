r"""Inverse kinematics of the camera: joint positions that put the optical frame at a
given pose (the calibration acquisition poses the arm with it).

Damped least squares on the camera-twist Jacobian of :class:`~qp_servo.robots.base.
Kinematics` (optical frame). At :math:`q` with optical pose :math:`(R, p)` and the goal
:math:`(R^*, p^*)`, the error twist in the optical frame is

.. math::

    e = \begin{bmatrix} R^T (p^* - p) \\ \log(R^T R^*)^\vee \end{bmatrix}, \qquad
    \Delta q = J^T (J J^T + \lambda^2 I)^{-1} e,

and :math:`q \leftarrow \mathrm{clip}(q + \Delta q, q_{min}, q_{max})` until the error
is below the tolerances. The damping :math:`\lambda` keeps the steps bounded near
singularities; a goal out of reach or forbidden by the joint limits stalls, and ends
unconverged (None).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from .base import Kinematics

#: Damping of the least-squares steps (m and rad mixed: the error's units).
DAMPING = 1e-3
#: Convergence: position error (m) and rotation error (rad).
POSITION_TOLERANCE_M = 1e-7
ROTATION_TOLERANCE_RAD = 1e-7
#: Give up when the error has not shrunk by STALL_PROGRESS (relative) in
#: STALL_ITERATIONS steps: the goal is out of reach.
STALL_PROGRESS = 0.01
STALL_ITERATIONS = 20


def pose_error(
    rotation: np.ndarray, position: np.ndarray, goal_rotation: np.ndarray, goal_position: np.ndarray
) -> np.ndarray:
    """The error twist (6,) of the module docstring: position (m) then rotation vector
    (rad), both in the current optical frame."""
    return np.concatenate(
        [
            rotation.T @ (goal_position - position),
            Rotation.from_matrix(rotation.T @ goal_rotation).as_rotvec(),
        ]
    )


def solve_camera_pose(
    kinematics: Kinematics,
    q0: np.ndarray,
    goal_rotation: np.ndarray,
    goal_position: np.ndarray,
    max_iterations: int = 300,
) -> np.ndarray | None:
    """Joint positions whose optical frame is at the goal, from ``q0``, or None.

    Args:
        kinematics: The robot (its camera pose, Jacobian and position limits).
        q0: Start configuration (n,).
        goal_rotation: World-from-optical rotation (3, 3) of the goal.
        goal_position: The goal's optical centre (3,), world frame, m.
        max_iterations: Steps before giving up.

    Returns:
        q (n,) within the position limits, or None when the goal is not reached to
        :data:`POSITION_TOLERANCE_M` and :data:`ROTATION_TOLERANCE_RAD`.
    """
    limits = kinematics.limits
    q = np.clip(np.asarray(q0, dtype=float).copy(), limits.q_min, limits.q_max)
    best, since_best = np.inf, 0
    for _ in range(max_iterations):
        rotation, position, jacobian = kinematics.camera_pose_and_jacobian(q)
        error = pose_error(rotation, position, goal_rotation, goal_position)
        if (
            np.linalg.norm(error[:3]) < POSITION_TOLERANCE_M
            and np.linalg.norm(error[3:]) < ROTATION_TOLERANCE_RAD
        ):
            return q
        size = float(np.linalg.norm(error))
        if size < (1.0 - STALL_PROGRESS) * best:
            best, since_best = size, 0
        else:
            since_best += 1
            if since_best >= STALL_ITERATIONS:
                return None  # Out of reach, or held by a joint limit.
        gram = jacobian @ jacobian.T + DAMPING**2 * np.eye(6)
        q = np.clip(q + jacobian.T @ np.linalg.solve(gram, error), limits.q_min, limits.q_max)
    return None
