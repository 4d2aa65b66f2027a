r"""An arm read from any MJCF model: its controlled joints, camera and velocity servos.

Kinematics (what the law sees). The camera-twist Jacobian in the optical frame is

.. math::

    J_c = \begin{bmatrix} R^T & 0 \\ 0 & R^T \end{bmatrix}
          \begin{bmatrix} J_p \\ J_r \end{bmatrix}_{[:, \text{controlled}]}

with :math:`J_p, J_r` from ``mj_jac`` at the camera's centre on its body (world
frame) and :math:`R` the world-from-optical rotation of the MuJoCo camera
(:func:`~qp_servo.camera.optical_pose`). Taking the Jacobian at the camera itself is
the exact form of the paper's eqs. 3-4 (erratum 2: no offset approximation).

Simulation (what the loop drives). In dynamic mode each controlled joint has one
velocity actuator (``<velocity>``: force :math:`k_v(\dot q_{cmd} - \dot q)`), and
the physics runs the control period in whole physics steps; in kinematic mode
:math:`q_{k+1} = q_k + T\dot q_{cmd}` exactly.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from ..camera import MUJOCO_TO_OPTICAL, camera_id, optical_pose
from ..exceptions import SceneError
from .base import Kinematics, SteppedRobot
from .limits import ArmLimits


def joint_indices(model: mujoco.MjModel, joints: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """(qpos indices, dof indices) of named hinge or slide joints."""
    ids = [model.joint(name).id for name in joints]
    return model.jnt_qposadr[ids].copy(), model.jnt_dofadr[ids].copy()


def position_limits(model: mujoco.MjModel, joints: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """Position limits of named joints from the model's ranges; +-inf when unlimited.

    Raises:
        SceneError: A joint whose range MuJoCo ignored: inverted (lo > hi) or of zero
            width other than MuJoCo's default ``0 0`` (no range), which MuJoCo takes as
            unlimited under ``autolimits`` (it refuses them itself with
            ``limited="true"``).
    """
    ids = [model.joint(name).id for name in joints]
    limited = model.jnt_limited[ids].astype(bool)
    ranges = model.jnt_range[ids]
    for name, bounded, (lo, hi) in zip(joints, limited, ranges.tolist(), strict=True):
        if not bounded and (lo > hi or (lo == hi and lo != 0.0)):
            what = "inverted" if lo > hi else "of zero width"
            raise SceneError(
                f'joint {name!r}: its range "{lo:g} {hi:g}" is {what}, which MuJoCo takes '
                'as no limit: give range="lo hi" with lo < hi (or no range for an '
                "unlimited joint)"
            )
    lower = np.where(limited, ranges[:, 0], -np.inf)
    upper = np.where(limited, ranges[:, 1], np.inf)
    return lower, upper


class ArmKinematics(Kinematics):
    """The camera Jacobian of an arm, on the law's private model.

    Args:
        model: The robot's model (the law's own copy: :meth:`Scene.kinematics` gives
            one without the target).
        joints: Names of the controlled joints, in command order.
        camera: Name of the eye camera.
        qdot_max: Velocity bound of each controlled joint (n,).
        qddot_max: Acceleration bound of each (n,), or None (the model declares none).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        joints: Sequence[str],
        camera: str,
        qdot_max: np.ndarray,
        qddot_max: np.ndarray | None = None,
    ) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.joint_names = tuple(joints)
        self.camera = camera
        self._camera_id = camera_id(model, camera)
        self._camera_body = int(model.cam_bodyid[self._camera_id])
        # A fixed camera (the eye-in-hand case) sits at a constant pose in its body: its
        # optical frame is computed from the body's pose, without mj_camlight.
        self._fixed = int(model.cam_mode[self._camera_id]) == int(
            mujoco.mjtCamLight.mjCAMLIGHT_FIXED
        )
        mat = np.empty(9)
        mujoco.mju_quat2Mat(mat, model.cam_quat[self._camera_id])
        self._body_r_optical = mat.reshape(3, 3) @ MUJOCO_TO_OPTICAL
        self._body_p_camera = model.cam_pos[self._camera_id].copy()
        self.qpos_indices, self.dof_indices = joint_indices(model, joints)
        lower, upper = position_limits(model, joints)
        self.limits = ArmLimits(
            lower,
            upper,
            np.asarray(qdot_max, dtype=float).copy(),
            None if qddot_max is None else np.asarray(qddot_max, dtype=float).copy(),
        )
        self._jac = np.empty((6, model.nv))
        # Index the controlled joints by slices when they are contiguous (the usual
        # case): the Jacobian runs every control step.
        self._qpos = _as_slice(self.qpos_indices)
        self._dofs = _as_slice(self.dof_indices)

    def _pose(self, q: np.ndarray, com: bool) -> tuple[np.ndarray, np.ndarray]:
        """Forward kinematics at q (and the com terms Jacobians need): camera pose."""
        data = self.data
        data.qpos[self._qpos] = q
        mujoco.mj_kinematics(self.model, data)
        if com:
            mujoco.mj_comPos(self.model, data)
        if self._fixed:
            body_rot = data.xmat[self._camera_body].reshape(3, 3)
            point = data.xpos[self._camera_body] + body_rot @ self._body_p_camera
            return body_rot @ self._body_r_optical, point
        mujoco.mj_camlight(self.model, data)
        rot, _ = optical_pose(self.model, data, self._camera_id)
        return rot, data.cam_xpos[self._camera_id].copy()

    def camera_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rot, point = self._pose(q, com=False)
        return rot.copy(), np.array(point)

    def camera_jacobian(self, q: np.ndarray) -> np.ndarray:
        return self.camera_pose_and_jacobian(q)[2]

    def camera_pose_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One forward-kinematics pass for both (the QP's world estimator needs both)."""
        rot, point = self._pose(q, com=True)
        rot, point = rot.copy(), np.array(point)
        data = self.data
        jac = self._jac
        mujoco.mj_jac(self.model, data, jac[:3], jac[3:], point, self._camera_body)
        out = np.empty((6, self.size))
        cols = jac[:, self._dofs]
        np.matmul(rot.T, cols[:3], out=out[:3])
        np.matmul(rot.T, cols[3:], out=out[3:])
        return rot, point, out


class ArmRobot(SteppedRobot):
    """An arm in the simulation: reads its joints, executes commands.

    Args:
        model: The simulation model.
        kinematics: The law-side kinematics (its joint names and limits are used).
        camera: Name of the eye camera in ``model``.
        actuators: Actuator ids, one per controlled joint (dynamic mode), or None for
            kinematic mode.
        physics_steps: Physics steps per control period (dynamic mode); the loop sets
            the model's timestep so that they fill the period exactly.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        kinematics: Kinematics,
        camera: str,
        actuators: np.ndarray | None,
        physics_steps: int = 1,
    ) -> None:
        self.model = model
        self.kinematics = kinematics
        self.camera = camera
        self._camera_id = camera_id(model, camera)
        self.qpos_indices, self.dof_indices = joint_indices(model, kinematics.joint_names)
        self.actuators = None if actuators is None else np.asarray(actuators, dtype=int)
        self.physics_steps = int(physics_steps)

    @property
    def kinematic(self) -> bool:
        """Whether commands are integrated exactly instead of simulated."""
        return self.actuators is None

    def reset(self, data: mujoco.MjData, q0: np.ndarray) -> None:
        data.qpos[self.qpos_indices] = q0
        data.qvel[self.dof_indices] = 0.0

    def state(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        return data.qpos[self.qpos_indices].copy(), data.qvel[self.dof_indices].copy()

    def apply(self, data: mujoco.MjData, qdot_cmd: np.ndarray, period: float) -> None:
        if self.actuators is None:
            data.qpos[self.qpos_indices] += period * qdot_cmd
            data.qvel[self.dof_indices] = qdot_cmd
            data.time += period
            return
        data.ctrl[self.actuators] = qdot_cmd
        for _ in range(self.physics_steps):
            mujoco.mj_step(self.model, data)

    def camera_pose(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        return optical_pose(self.model, data, self._camera_id)


def _as_slice(indices: np.ndarray) -> slice | np.ndarray:
    """``indices`` as a slice if they are consecutive, else the array itself."""
    if len(indices) and np.array_equal(indices, np.arange(indices[0], indices[0] + len(indices))):
        return slice(int(indices[0]), int(indices[0]) + len(indices))
    return indices
