r"""The Puma 560 as the controllers see it: joint names, limits, the camera Jacobian.

The arm's velocity bounds are configured here once and shared by every controller
(the QP enforces them; the paper's laws, which have none, are only *measured*
against them).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from .camera import EYE_OPTICAL_SITE
from .exceptions import SceneError

JOINT_NAMES: tuple[str, ...] = ("j1", "j2", "j3", "j4", "j5", "j6")

#: Nominal configuration qn (rad): non-singular, camera looking forward (world +x).
QN = np.array([0.0, np.pi / 4, -np.pi, 0.0, np.pi / 4, 0.0])

#: Joint velocity bounds in rad/s. Not from the reference data: conservative values
#: below the Puma 560's rated joint speeds (about 2-4 rad/s), faster on the wrist.
QDOT_MAX = np.array([1.0, 1.0, 1.0, 1.5, 1.5, 1.5])


@dataclass(frozen=True)
class ArmLimits:
    """Joint position limits (rad) and velocity bounds (rad/s), each shape (6,)."""

    q_min: np.ndarray
    q_max: np.ndarray
    qdot_max: np.ndarray

    @classmethod
    def from_model(cls, model: mujoco.MjModel, qdot_max: np.ndarray = QDOT_MAX) -> ArmLimits:
        """Position limits from the scene's joint ranges (Wang & Chen), given bounds."""
        ids = joint_ids(model)
        ranges = model.jnt_range[ids]
        return cls(ranges[:, 0].copy(), ranges[:, 1].copy(), np.asarray(qdot_max, dtype=float))

    def position_violation(self, q: np.ndarray, tol: float = 1e-9) -> bool:
        """Whether q lies outside [q_min, q_max] by more than ``tol``."""
        return bool(np.any(q < self.q_min - tol) or np.any(q > self.q_max + tol))

    def velocity_violation(self, qdot: np.ndarray, tol: float = 1e-6) -> bool:
        """Whether any |qdot_i| exceeds its bound by more than ``tol`` (relative)."""
        return bool(np.any(np.abs(qdot) > self.qdot_max * (1.0 + tol)))


def joint_ids(model: mujoco.MjModel) -> np.ndarray:
    """Model joint ids of j1..j6, in order."""
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in JOINT_NAMES]
    if min(ids) < 0:
        raise SceneError("the model lacks one of the joints j1..j6")
    return np.array(ids)


def camera_jacobian(
    model: mujoco.MjModel, data: mujoco.MjData, site: str = EYE_OPTICAL_SITE
) -> np.ndarray:
    r"""Jacobian :math:`J_c(q)` (6 x nv) of the camera twist in the optical frame.

    :math:`\xi_c = (v, \omega) = J_c \dot q` with :math:`v` the velocity of the optical
    centre (m/s) and :math:`\omega` the angular velocity (rad/s), both expressed in the
    optical frame: :math:`J_c = \operatorname{diag}(R^T, R^T) J_{site}` with
    :math:`J_{site}` from ``mj_jacSite`` (world frame) and :math:`R` the site's
    world-from-optical rotation. Taking the Jacobian at the camera site is the exact
    form of the paper's eq. 3-4 (erratum 2: no offset approximation).
    Requires ``mj_kinematics`` (and ``mj_comPos``) to have run on ``data``.
    """
    site_id = model.site(site).id
    jac = np.empty((6, model.nv))
    mujoco.mj_jacSite(model, data, jac[:3], jac[3:], site_id)
    rot = data.site_xmat[site_id].reshape(3, 3)
    jac[:3] = rot.T @ jac[:3]
    jac[3:] = rot.T @ jac[3:]
    return jac
