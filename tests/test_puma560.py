"""The MJCF arm against the reference Puma 560 (roboticstoolbox-python 1.5.0, DH
Puma560), values copied from the project's shared reference puma560_reference.json."""

import mujoco
import numpy as np
import pytest

from qp_servo.scene.contract import load_scene
from qp_servo.scene.files import load_model

CONFIGS = {
    "qz": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    "qr": [0.0, np.pi / 2, -np.pi / 2, 0.0, 0.0, 0.0],
    "qs": [0.0, 0.0, -np.pi / 2, 0.0, 0.0, 0.0],
    "qn": [0.0, np.pi / 4, -np.pi, 0.0, np.pi / 4, 0.0],
}
FKINE = {  # fkine(q): rotation and position of the flange in the base frame.
    "qz": ([[1, 0, 0], [0, 1, 0], [0, 0, 1]], [0.4521, -0.15005, 1.1036299999999999]),
    "qr": (
        [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
        [0.020300000000000026, -0.15004999999999996, 1.53543],
    ),
    "qs": ([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], [0.8636, -0.15005000000000002, 0.6515299999999999]),
    "qn": (
        [[0, 0, 1], [0, 1, 0], [-1, 0, 0]],
        [0.5963031485746156, -0.15005000000000002, 0.6574757323419129],
    ),
}
JACOB0_QN = np.array(
    [
        [0.15005000000000002, 0.014354267658086905, 0.31968297577443816, 0.0, 0.0, 0.0],
        [0.5963031485746155, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.5963031485746155, 0.2909744404582643, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.7071067811865476, 0.0, 1.0],
        [0.0, -1.0, -1.0, 0.0, -1.0, 0.0],
        [1.0, 0.0, 0.0, -0.7071067811865475, 0.0, 0.0],
    ]
)
GRAVLOAD_QN = [0.0, 31.63988037835712, 6.0351380230105125, 0.0, 0.0282528, 0.0]
QLIM_DEG = [(-160, 160), (-45, 225), (-225, 45), (-110, 170), (-100, 100), (-266, 266)]


@pytest.fixture(scope="module")
def model():
    return load_model("puma560")


@pytest.mark.parametrize("name", list(CONFIGS))
def test_flange_fk_matches_reference(model, name):
    data = mujoco.MjData(model)
    data.qpos[:] = CONFIGS[name]
    mujoco.mj_kinematics(model, data)
    rot, pos = FKINE[name]
    np.testing.assert_allclose(data.site("flange").xpos, pos, atol=1e-9)
    np.testing.assert_allclose(data.site("flange").xmat.reshape(3, 3), rot, atol=1e-9)


def test_flange_jacobian_at_qn_matches_reference(model):
    data = mujoco.MjData(model)
    data.qpos[:] = CONFIGS["qn"]
    mujoco.mj_forward(model, data)
    jac = np.zeros((6, 6))
    mujoco.mj_jacSite(model, data, jac[:3], jac[3:], model.site("flange").id)
    np.testing.assert_allclose(jac, JACOB0_QN, atol=1e-9)


def test_gravity_load_at_qn_matches_reference(model):
    data = mujoco.MjData(model)
    data.qpos[:] = CONFIGS["qn"]
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.qfrc_bias, GRAVLOAD_QN, atol=1e-9)
    # The servos carry it: gravity compensation through the actuators.
    np.testing.assert_allclose(data.qfrc_gravcomp, GRAVLOAD_QN, atol=1e-9)


QN = np.array([0.0, np.pi / 4, -np.pi, 0.0, np.pi / 4, 0.0])


def test_joint_limits_are_wang_and_chen():
    scene = load_scene("sphere_tracking")
    np.testing.assert_allclose(scene.home, QN)  # The home keyframe is qn.
    limits = scene.kinematics().limits
    np.testing.assert_allclose(np.rad2deg(limits.q_min), [a for a, _ in QLIM_DEG], atol=1e-9)
    np.testing.assert_allclose(np.rad2deg(limits.q_max), [b for _, b in QLIM_DEG], atol=1e-9)
    assert not limits.position_violation(QN)


def test_optical_site_is_the_camera_in_cv_convention(model):
    data = mujoco.MjData(model)
    data.qpos[:] = QN
    mujoco.mj_forward(model, data)
    cam, site = data.cam("eye"), data.site("eye_optical")
    np.testing.assert_allclose(site.xpos, cam.xpos, atol=1e-12)
    r_mj = cam.xmat.reshape(3, 3)
    np.testing.assert_allclose(site.xmat.reshape(3, 3), r_mj @ np.diag([1, -1, -1]), atol=1e-12)
    # At qn the camera looks along world +x, image right = world -y, down = world -z.
    np.testing.assert_allclose(
        site.xmat.reshape(3, 3), [[0, 0, 1], [-1, 0, 0], [0, -1, 0]], atol=1e-12
    )
    offset = np.linalg.norm(site.xpos - data.site("flange").xpos)
    assert 0.01 < offset < 0.1
