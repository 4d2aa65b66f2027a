r"""Inverse kinematics of the camera: joint positions at which the optical frame has a
given pose, within the joint limits.

:func:`reach` looks for joint positions :math:`q` within the limits less a margin at
which the optical frame :math:`o` has a given world pose :math:`{}^wT_o^*`. mink
servoes a frame of its model, not a MuJoCo camera, so the task is put on the camera's
body :math:`b`, whose goal follows from the fixed mount :math:`{}^bT_o` (read from the
robot's own forward kinematics at the start): :math:`{}^wT_b^* = {}^wT_o^*\,
({}^bT_o)^{-1}`. Each iteration solves mink's IK QP

.. math::

    \min_{\Delta q}\ \| J_b \Delta q + e_b \|^2 + \epsilon \|\Delta q\|^2
    \quad \text{s.t.}\ q_{min} + m \le q + \Delta q \le q_{max} - m

(``mink.FrameTask`` with ``mink.ConfigurationLimit``, ``mink.solve_ik``) and
integrates :math:`q \leftarrow q + \Delta q`, from the start configuration and then
from seeded random ones (a goal beyond reach, or one the limits forbid, stalls). The
pose found is then checked on the robot's own forward kinematics
(:meth:`~qp_servo.robots.base.Kinematics.camera_pose`) to :data:`POSITION_TOLERANCE_M`
and :data:`ROTATION_TOLERANCE_RAD` of the pose error (:func:`pose_error`): at
:math:`q` with optical pose :math:`(R, p)` and the goal :math:`(R^*, p^*)`,

.. math::

    e = \begin{bmatrix} R^T (p^* - p) \\ \log(R^T R^*)^\vee \end{bmatrix}

(m, then rad, both in the current optical frame). A free camera
(:class:`~qp_servo.robots.free_camera.FreeCameraKinematics`) reaches every pose: its
"joints" are the pose coordinates themselves. :func:`reach` checks, when a start pose
is drawn, that its goal can be reached (:mod:`qp_servo.start_poses`);
:class:`CameraPoseIK` gives the QP law's joint guidance its goal joints.

The simulated calibration acquisition (:mod:`qp_servo.acquisition.collect`) poses the
arm with :class:`CameraPoseIK` too, within the joint limits (no margin).
"""

from __future__ import annotations

import mink
import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from .base import Kinematics
from .free_camera import FreeCameraKinematics

#: Pose tolerances of a reached goal: m and rad.
POSITION_TOLERANCE_M = 1e-4
ROTATION_TOLERANCE_RAD = 1e-3
#: Damping of mink's IK steps (its ``damping``, on the step's squared norm).
IK_DAMPING = 1e-3
#: The QP solver of the IK steps (through qpsolvers).
IK_SOLVER = "daqp"


def pose_error(
    rotation: np.ndarray, position: np.ndarray, goal_rotation: np.ndarray, goal_position: np.ndarray
) -> np.ndarray:
    """The error :math:`e` (6,) of the module docstring from the optical frame at
    (``rotation`` world-from-optical, ``position`` m) to the goal pose: translation (m),
    then rotation vector (rad), both in the current optical frame."""
    return np.concatenate(
        [
            rotation.T @ (np.asarray(goal_position) - position),
            Rotation.from_matrix(rotation.T @ np.asarray(goal_rotation)).as_rotvec(),
        ]
    )


class CameraPoseIK:
    """mink's IK for a pose of the optical frame, built once and solved many times
    (one ``mink.Configuration``, one ``FrameTask``, one limit): :func:`reach` for one
    goal, or a goal that moves a little between calls, warm-started at the last
    solution (the QP law's joint guidance).

    Args:
        kinematics: The robot as a law sees it (its private model: mink's). Not a
            free camera: its "joints" are the pose (:func:`reach` says so).
        q_ref: Joints at which the camera's fixed mount on its body is read (n,).
        margin: Kept from each joint limit (rad or m), as the QP's limit margin.
    """

    def __init__(self, kinematics: Kinematics, q_ref: np.ndarray, margin: float = 0.05) -> None:
        self.kinematics = kinematics
        model = kinematics.model
        self.configuration = mink.Configuration(model)
        q_ref = np.asarray(q_ref, dtype=float)
        body, mount = _camera_mount(kinematics, self.configuration, q_ref)
        self._mount_inverse = mount.inverse()
        self.task = mink.FrameTask(body, "body", position_cost=1.0, orientation_cost=1.0)
        self.limits = [mink.ConfigurationLimit(model, min_distance_from_limits=margin)]
        lim = kinematics.limits
        #: The joint box the solutions keep to (unlimited joints: within pi of q_ref).
        self.lo = np.where(np.isfinite(lim.q_min), lim.q_min + margin, q_ref - np.pi)
        self.hi = np.where(np.isfinite(lim.q_max), lim.q_max - margin, q_ref + np.pi)

    def solve(
        self, rotation: np.ndarray, position: np.ndarray, q_start: np.ndarray, iterations: int
    ) -> np.ndarray | None:
        """Joints (n,) within the box at which the optical frame has the pose
        (``rotation`` world-from-optical, ``position`` m, world), from at most
        ``iterations`` IK steps started at ``q_start``; None if none was found."""
        rotation = np.asarray(rotation, dtype=float)
        position = np.asarray(position, dtype=float)
        goal = mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(rotation), position)
        self.task.set_target(goal @ self._mount_inverse)
        start = np.clip(np.asarray(q_start, dtype=float), self.lo, self.hi)
        q = _solve(self.kinematics, self.configuration, self.task, self.limits, start, iterations)
        if q is None:
            return None
        error = pose_error(*self.kinematics.camera_pose(q), rotation, position)
        inside = np.all(q >= self.lo - 1e-9) and np.all(q <= self.hi + 1e-9)
        if (
            inside
            and np.linalg.norm(error[:3]) < POSITION_TOLERANCE_M
            and np.linalg.norm(error[3:]) < ROTATION_TOLERANCE_RAD
        ):
            return q
        return None


def reach(
    kinematics: Kinematics,
    rotation: np.ndarray,
    position: np.ndarray,
    q_start: np.ndarray,
    margin: float = 0.05,
    restarts: int = 8,
    iterations: int = 100,
    seed: int = 0,
) -> np.ndarray | None:
    """Joint positions (n,) within ``[q_min + margin, q_max - margin]`` at which the
    optical frame has the pose (``rotation`` world-from-optical, ``position`` m, world),
    or None if none was found from ``q_start`` and ``restarts`` seeded random starts.

    Args:
        kinematics: The robot as a law sees it (its private model: mink's).
        rotation, position: The wanted pose of the optical frame, world frame.
        q_start: The first start (n,), e.g. the run's start configuration.
        margin: Kept from each joint limit (rad or m), as the QP's limit margin.
        restarts: Random starts after ``q_start`` (uniform within the limits).
        iterations: IK steps per start.
        seed: Seeds the random starts.
    """
    rotation = np.asarray(rotation, dtype=float)
    position = np.asarray(position, dtype=float)
    if isinstance(kinematics, FreeCameraKinematics):
        return np.concatenate([position, Rotation.from_matrix(rotation).as_rotvec()])
    q_start = np.asarray(q_start, dtype=float)
    ik = CameraPoseIK(kinematics, q_start, margin)
    rng = np.random.default_rng(seed)
    starts = [q_start] + [rng.uniform(ik.lo, ik.hi) for _ in range(restarts)]
    for start in starts:
        q = ik.solve(rotation, position, start, iterations)
        if q is not None:
            return q
    return None


def _camera_mount(kinematics: Kinematics, configuration: mink.Configuration, q: np.ndarray):
    """The camera's body name in mink's model and the optical frame in it, ``{}^bT_o``,
    from the robot's forward kinematics at q (a fixed mount: the same at every q)."""
    qpos = configuration.q.copy()
    qpos[kinematics.qpos_indices] = q
    configuration.update(qpos)
    camera = getattr(kinematics, "camera", None)
    model = kinematics.model
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    body = model.body(int(model.cam_bodyid[cam])).name
    rot, pos = kinematics.camera_pose(q)
    optical = mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(rot), pos)
    world_body = configuration.get_transform_frame_to_world(body, "body")
    return body, world_body.inverse() @ optical


def _solve(kinematics, configuration, task, limits, start, iterations) -> np.ndarray | None:
    qpos = configuration.q.copy()
    qpos[kinematics.qpos_indices] = start
    configuration.update(qpos)
    for _ in range(iterations):
        try:
            velocity = mink.solve_ik(
                configuration, [task], 1.0, IK_SOLVER, damping=IK_DAMPING, limits=limits
            )
        except mink.NoSolutionFound:
            return None
        configuration.integrate_inplace(velocity, 1.0)
        if np.linalg.norm(task.compute_error(configuration)) < 0.1 * POSITION_TOLERANCE_M:
            break
    return configuration.q[kinematics.qpos_indices].copy()
