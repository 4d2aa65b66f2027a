"""The robots: camera Jacobians against finite differences on every built-in arm, the
free camera's exact SE(3) integration, and arms with any number of joints."""

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from qp_servo.camera import optical_pose
from qp_servo.robots import FreeCamera, FreeCameraKinematics
from qp_servo.scene.contract import load_scene

ARMS = ["sphere_tracking", "panda_sphere", "ur5e_sphere"]


def _pose(model, data, q, qpos_ids):
    data.qpos[qpos_ids] = q
    mujoco.mj_kinematics(model, data)
    mujoco.mj_camlight(model, data)
    return optical_pose(model, data, "eye")


@pytest.mark.parametrize("name", ARMS)
def test_camera_jacobian_matches_finite_differences(name):
    """J_c maps qdot to the optical-frame twist (v, w): check against pose differences."""
    scene = load_scene(name)
    kin = scene.kinematics()
    model, data = kin.model, mujoco.MjData(kin.model)
    rng = np.random.default_rng(3)
    eps = 1e-6
    for _ in range(3):
        q = scene.home + rng.uniform(-0.3, 0.3, scene.size)
        jac = kin.camera_jacobian(q)
        r0, _ = _pose(model, data, q, kin.qpos_indices)
        numeric = np.zeros((6, scene.size))
        for j in range(scene.size):
            dq = np.zeros(scene.size)
            dq[j] = eps
            r1, p1 = _pose(model, data, q + dq, kin.qpos_indices)
            r2, p2 = _pose(model, data, q - dq, kin.qpos_indices)
            numeric[:3, j] = r0.T @ (p1 - p2) / (2 * eps)
            dr = r0.T @ (r1 - r2) / (2 * eps)  # = [w]x in the optical frame.
            numeric[3:, j] = [dr[2, 1], dr[0, 2], dr[1, 0]]
        np.testing.assert_allclose(jac, numeric, atol=1e-7)


def test_law_model_has_no_target():
    scene = load_scene("sphere_tracking")
    kin = scene.kinematics()
    assert mujoco.mj_name2id(kin.model, mujoco.mjtObj.mjOBJ_BODY, "target") < 0
    assert kin.model.nmocap == 0 and kin.size == 6


def test_free_camera_integrates_a_constant_twist_exactly():
    """A held twist moves the camera along exp(t [xi]): a screw motion; one step of
    T = 2 s equals 100 steps of 0.02 s (exact integration), and equals the closed form
    of a pure rotation plus a translation along the rotation axis."""
    scene = load_scene("free_camera_sphere", robot="free-camera")
    kin = FreeCameraKinematics(10.0, 10.0)
    twist = np.array([0.0, 0.0, 0.1, 0.0, 0.0, 0.5])  # Screw about the optical axis.
    poses = []
    for steps, period in ((1, 2.0), (100, 0.02)):
        cam = FreeCamera(scene.model, scene.camera, kin)
        data = mujoco.MjData(scene.model)
        cam.reset(data, scene.home)
        for _ in range(steps):
            cam.apply(data, twist, period)
        poses.append(cam.camera_pose(data))
        mujoco.mj_forward(scene.model, data)
        rot, pos = optical_pose(scene.model, data, "eye")  # The mocap body followed.
        np.testing.assert_allclose(rot, poses[-1][0], atol=1e-12)
        np.testing.assert_allclose(pos, poses[-1][1], atol=1e-12)
    np.testing.assert_allclose(poses[0][0], poses[1][0], atol=1e-12)
    np.testing.assert_allclose(poses[0][1], poses[1][1], atol=1e-12)
    r0 = Rotation.from_rotvec(scene.home[3:]).as_matrix()
    expected_rot = r0 @ Rotation.from_rotvec([0.0, 0.0, 1.0]).as_matrix()
    np.testing.assert_allclose(poses[0][0], expected_rot, atol=1e-12)
    np.testing.assert_allclose(poses[0][1], scene.home[:3] + r0 @ [0.0, 0.0, 0.2], atol=1e-12)
    assert np.array_equal(kin.camera_jacobian(np.zeros(6)), np.eye(6))
