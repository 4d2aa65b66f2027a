"""The Franka Research 3 scenes (scenes/fr3.xml, fr3_sphere.xml, fr3_marker.xml):
kinematics against the published DH table and against franky's own FR3 model, the eye
mount file against the camera, the law's bounds against the published and franky's
limits, the keyframe against franky-sim's start pose, and the servos.

The tests that need franky or franky-sim skip when franky is not installed; franky-sim
runs in its own process (tests/franky_sim_process.py).
"""

from __future__ import annotations

import importlib.metadata
import json
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pytest
from franky_sim_process import NO_FRANKY, connect, franky, franky_sim_fixture  # noqa: F401
from scipy.spatial.transform import Rotation

from qp_servo.camera import optical_pose
from qp_servo.rendering.renderer import EyeRenderer
from qp_servo.scene import load_scene
from qp_servo.scene.files import scenes_dir
from qp_servo.targets.marker.detector import detect_marker
from qp_servo.targets.marker.geometry import marker_corners
from qp_servo.targets.sphere.detection import detect_sphere

# Franka Control Interface documentation, "Robot and interface specifications":
# the FR3's DH table (the Panda's), modified (Craig) convention, rows
# (a_{i-1}, d_i, alpha_{i-1}), T_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(q_i) Tz(d_i);
# the flange is Tz(0.107) in frame {7}.
DH = [
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -np.pi / 2),
    (0.0, 0.316, np.pi / 2),
    (0.0825, 0.0, np.pi / 2),
    (-0.0825, 0.384, -np.pi / 2),
    (0.0, 0.0, np.pi / 2),
    (0.088, 0.0, np.pi / 2),
]
FLANGE_D = 0.107

# The same page, "Limits for Franka Research 3".
Q_MIN = np.array([-2.7437, -1.7837, -2.9007, -3.0421, -2.8065, 0.5445, -3.0159])
Q_MAX = np.array([2.7437, 1.7837, 2.9007, -0.1518, 2.8065, 4.5169, 3.0159])
QDOT_MAX = np.array([2.62, 2.62, 2.62, 2.62, 5.26, 4.18, 5.26])
QDDOT_MAX = np.full(7, 10.0)
JERK_MAX = np.full(7, 5000.0)
TAU_MAX = np.array([87.0, 87, 87, 87, 12, 12, 12])
#: The law's bounds are SAFETY_FACTOR x min(published, franky's) (fr3.xml's header).
SAFETY_FACTOR = 0.5
# franky's limits (franky-control 2.0.0), the Panda's: checked live against the
# robot below; these copies let the franky-free tests check the file.
FRANKY_QDOT_MAX = np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61])
FRANKY_QDDOT_MAX = np.array([15.0, 7.5, 10, 12.5, 15, 20, 20])
FRANKY_JERK_MAX = np.array([7500.0, 3750, 5000, 6250, 7500, 10000, 10000])

SCENES = ["fr3", "fr3_sphere", "fr3_marker"]
TRACKING = ["fr3_sphere", "fr3_marker"]
TARGET_DISTANCE = 0.8  # m along the optical axis at home.
MUJOCO_TO_OPTICAL = np.diag([1.0, -1.0, -1.0])


def rot_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def trans(x: float, y: float, z: float) -> np.ndarray:
    out = np.eye(4)
    out[:3, 3] = (x, y, z)
    return out


def dh_flange(q: np.ndarray) -> np.ndarray:
    """Base-from-flange (4, 4) from the DH table."""
    pose = np.eye(4)
    for (a, d, alpha), qi in zip(DH, q, strict=True):
        pose = pose @ rot_x(alpha) @ trans(a, 0, 0) @ rot_z(qi) @ trans(0, 0, d)
    return pose @ trans(0, 0, FLANGE_D)


def load(name: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(scenes_dir() / f"{name}.xml"))


def home_data(model: mujoco.MjModel) -> mujoco.MjData:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    return data


def joint_ids(model: mujoco.MjModel) -> np.ndarray:
    return np.array([model.joint(f"joint{i}").id for i in range(1, 8)])


class Arm:
    """fr3.xml's flange and camera in the base frame (the body ``base``, franky's O)."""

    def __init__(self) -> None:
        self.model = load("fr3")
        self.data = mujoco.MjData(self.model)
        self.qpos = self.model.jnt_qposadr[joint_ids(self.model)]

    def _pose(self, xpos: np.ndarray, xmat: np.ndarray) -> np.ndarray:
        base_r = self.data.body("base").xmat.reshape(3, 3)
        out = np.eye(4)
        out[:3, :3] = base_r.T @ xmat.reshape(3, 3)
        out[:3, 3] = base_r.T @ (xpos - self.data.body("base").xpos)
        return out

    def flange(self, q: np.ndarray) -> np.ndarray:
        """Base-from-flange (4, 4) at q."""
        self.data.qpos[self.qpos] = q
        mujoco.mj_kinematics(self.model, self.data)
        site = self.data.site("flange")
        return self._pose(site.xpos, site.xmat)


def random_configurations(count: int, seed: int = 20261217) -> np.ndarray:
    return np.random.default_rng(seed).uniform(Q_MIN, Q_MAX, size=(count, 7))


# --- (a) kinematics against the published table ------------------------------------


def test_flange_matches_the_published_dh_table():
    arm = Arm()
    for q in random_configurations(20):
        expected, got = dh_flange(q), arm.flange(q)
        np.testing.assert_allclose(got[:3, 3], expected[:3, 3], rtol=0, atol=1e-9)
        np.testing.assert_allclose(got[:3, :3], expected[:3, :3], rtol=0, atol=1e-9)


# --- (b) against franky's own model of the FR3 --------------------------------------


def _franky_flange(robot, state=None, q=None) -> np.ndarray:
    """Base-from-flange from franky's model (libfranka's FR3 model)."""
    if state is not None:
        return np.asarray(robot.model.pose(franky.Frame.Flange, state).matrix)
    identity = franky.Affine()
    return np.asarray(robot.model.pose(franky.Frame.Flange, q, identity, identity).matrix)


def _assert_same_pose(got: np.ndarray, expected: np.ndarray, atol: float) -> None:
    np.testing.assert_allclose(got[:3, 3], expected[:3, 3], rtol=0, atol=atol)
    np.testing.assert_allclose(got[:3, :3], expected[:3, :3], rtol=0, atol=atol)


@pytest.mark.slow
@pytest.mark.realtime
def test_flange_matches_frankys_model_at_the_start_pose_and_after_a_motion(franky_sim):
    """At franky-sim's start pose and at a second pose reached by a short joint
    velocity motion, the MJCF flange at the measured q equals franky's flange pose for
    the same state (libfranka's FR3 model), to 1e-9 (they agree to 1e-15)."""
    robot = connect(franky_sim.host)
    arm = Arm()
    state = robot.state
    q_start = np.array(state.q)
    _assert_same_pose(arm.flange(q_start), _franky_flange(robot, state=state), atol=1e-9)

    # Move 4 joints, 0.3 rad/s for 0.3 s, then wait (in robot time) for the stop.
    velocity = np.array([0.3, -0.3, 0.3, 0.3, 0.0, 0.0, 0.0])
    robot.move(franky.JointVelocityMotion(velocity, duration=franky.Duration(300)))
    t_end = robot.state.time.to_sec() + 0.2
    while robot.state.time.to_sec() < t_end:
        time.sleep(0.01)
    state = robot.state
    q_moved = np.array(state.q)
    assert np.max(np.abs(q_moved - q_start)) > 0.08, "the arm moved"
    _assert_same_pose(arm.flange(q_moved), _franky_flange(robot, state=state), atol=1e-9)


@pytest.mark.slow
@pytest.mark.realtime
def test_flange_matches_frankys_model_at_random_configurations(franky_sim):
    """franky's model evaluated at given q (identity flange-to-EE and EE-to-K): 1e-9."""
    robot = connect(franky_sim.host)
    arm = Arm()
    for q in random_configurations(20, seed=7):
        _assert_same_pose(arm.flange(q), _franky_flange(robot, q=q), atol=1e-9)


@pytest.mark.slow
@pytest.mark.realtime
def test_home_is_frankys_start_pose(franky_sim):
    """The keyframe `home` is franky-sim's start pose (fr3.xml rounds it to 1e-4 rad)."""
    robot = connect(franky_sim.host)
    q = np.array(robot.state.q)
    home = load("fr3").key("home").qpos[:7]
    np.testing.assert_allclose(q, home, rtol=0, atol=1e-4)


# --- (c) the eye mount file ---------------------------------------------------------


def test_mount_file_is_the_cameras_optical_frame_in_the_flange_frame():
    """The file's pose is the MuJoCo camera's, turned into the optical frame by
    R_optical = R_mujoco_cam diag(1, -1, -1), in the flange site's frame, at home and
    at random q, in every FR3 scene; and it is the optical frame the library uses."""
    mount = json.loads((scenes_dir() / "fr3_eye_mount.json").read_text())
    assert set(mount) == {"parent", "translation_m", "quaternion_wxyz"}
    assert mount["parent"] == "flange"
    wxyz = np.asarray(mount["quaternion_wxyz"])
    assert np.linalg.norm(wxyz) == pytest.approx(1.0, abs=1e-15)
    mount_r = Rotation.from_quat(wxyz, scalar_first=True).as_matrix()
    rng = np.random.default_rng(3)
    for name in SCENES:
        model = load(name)
        data = home_data(model)
        for q in [model.key("home").qpos[:7], *rng.uniform(Q_MIN, Q_MAX, size=(3, 7))]:
            data.qpos[model.jnt_qposadr[joint_ids(model)]] = q
            mujoco.mj_forward(model, data)
            site = data.site("flange")
            site_r = site.xmat.reshape(3, 3)
            cam_r = data.cam("eye").xmat.reshape(3, 3) @ MUJOCO_TO_OPTICAL
            cam_p = data.cam("eye").xpos
            translation = site_r.T @ (cam_p - site.xpos)
            np.testing.assert_allclose(translation, mount["translation_m"], rtol=0, atol=1e-12)
            np.testing.assert_allclose(site_r.T @ cam_r, mount_r, rtol=0, atol=1e-12)
            library_r, library_p = optical_pose(model, data, "eye")
            np.testing.assert_allclose(library_r, cam_r, rtol=0, atol=1e-15)
            np.testing.assert_allclose(library_p, cam_p, rtol=0, atol=1e-15)


def test_optical_axis_is_the_tool_axis():
    mount = json.loads((scenes_dir() / "fr3_eye_mount.json").read_text())
    rotation = Rotation.from_quat(mount["quaternion_wxyz"], scalar_first=True).as_matrix()
    np.testing.assert_allclose(rotation[:, 2], [0, 0, 1], atol=1e-15)
    assert mount["translation_m"][2] == pytest.approx(0.06)
    assert np.hypot(*mount["translation_m"][:2]) == pytest.approx(0.03)


# --- (d) limits and the law's bounds ------------------------------------------------


def _numeric(model: mujoco.MjModel, name: str) -> np.ndarray:
    return np.asarray(model.numeric(name).data, dtype=float)


def _actuator_of(model: mujoco.MjModel, joint: int) -> int:
    (act,) = np.flatnonzero(model.actuator_trnid[:, 0] == joint)
    return int(act)


def test_ctrlrange_is_the_tighter_limit_times_the_safety_factor():
    model = load("fr3")
    tighter = np.minimum(QDOT_MAX, FRANKY_QDOT_MAX)
    np.testing.assert_array_equal(_numeric(model, "velocity_limit"), tighter)
    assert _numeric(model, "safety_factor") == SAFETY_FACTOR
    for i, joint in enumerate(joint_ids(model)):
        act = _actuator_of(model, joint)
        assert model.actuator_ctrllimited[act]
        low, high = model.actuator_ctrlrange[act]
        assert high == -low == pytest.approx(SAFETY_FACTOR * tighter[i], rel=1e-15)
    np.testing.assert_allclose(
        _numeric(model, "acceleration_limit"), np.minimum(QDDOT_MAX, FRANKY_QDDOT_MAX)
    )
    np.testing.assert_allclose(_numeric(model, "jerk_limit"), np.minimum(JERK_MAX, FRANKY_JERK_MAX))
    # What the scene contract reads: the law's bounds.
    np.testing.assert_allclose(load_scene("fr3_sphere").velocity_bounds, SAFETY_FACTOR * tighter)


@pytest.mark.slow
@pytest.mark.realtime
def test_frankys_limits_are_the_ones_the_bounds_assume(franky_sim):
    """Live: franky's velocity, acceleration and jerk maxima (which it cannot raise)
    are the copies above, so the ctrlrange is min(published, franky) x factor."""
    robot = connect(franky_sim.host)
    np.testing.assert_array_equal(robot.joint_velocity_limit.max, FRANKY_QDOT_MAX)
    np.testing.assert_array_equal(robot.joint_acceleration_limit.max, FRANKY_QDDOT_MAX)
    np.testing.assert_array_equal(robot.joint_jerk_limit.max, FRANKY_JERK_MAX)
    model = load("fr3")
    bounds = np.array(
        [model.actuator_ctrlrange[_actuator_of(model, j), 1] for j in joint_ids(model)]
    )
    np.testing.assert_allclose(
        bounds, SAFETY_FACTOR * np.minimum(QDOT_MAX, robot.joint_velocity_limit.max), rtol=1e-15
    )


def test_position_and_torque_limits_are_the_datasheets():
    model = load("fr3")
    joints = joint_ids(model)
    assert np.all(model.jnt_limited[joints])
    np.testing.assert_array_equal(model.jnt_range[joints, 0], Q_MIN)
    np.testing.assert_array_equal(model.jnt_range[joints, 1], Q_MAX)
    np.testing.assert_array_equal(model.jnt_actfrcrange[joints, 1], TAU_MAX)
    for joint in joints:
        act = _actuator_of(model, joint)
        np.testing.assert_array_equal(model.jnt_actfrcrange[joint], model.actuator_forcerange[act])


def _franky_sim_assets() -> Path:
    """franky-sim's assets folder, found through its distribution (nothing of the
    package is imported: the test needs its files only)."""
    try:
        dist = importlib.metadata.distribution("franky-sim")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip(NO_FRANKY)
    return Path(dist.locate_file("franky_sim/assets"))


def test_limits_against_franky_sims_mjcf_and_frankys_urdf():
    """franky-sim's MJCF has the datasheet's ranges and torques; franky's URDF has the
    datasheet's velocities and torques but wider position limits (fr3.xml says so)."""
    assets = _franky_sim_assets()
    mjcf = ET.parse(assets / "fr3.xml").getroot()
    for i in range(1, 8):
        joint = mjcf.find(f".//joint[@name='fr3_joint{i}']")
        np.testing.assert_allclose(
            [float(x) for x in joint.get("range").split()],
            [Q_MIN[i - 1], Q_MAX[i - 1]],
            rtol=0,
            atol=0,
        )
        assert float(joint.get("actuatorfrcrange").split()[1]) == TAU_MAX[i - 1]
    urdf = ET.parse(assets / "fr3_clean.urdf").getroot()
    lower, upper = [], []
    for i in range(1, 8):
        limit = urdf.find(f"joint[@name='joint{i}']/limit")
        assert float(limit.get("velocity")) == QDOT_MAX[i - 1]
        assert float(limit.get("effort")) == TAU_MAX[i - 1]
        lower.append(float(limit.get("lower")))
        upper.append(float(limit.get("upper")))
    assert np.all(np.array(lower) <= Q_MIN) and np.all(np.array(upper) >= Q_MAX)
    assert np.any(np.array(lower) < Q_MIN), "the URDF's ranges are wider (as fr3.xml says)"


@pytest.mark.slow
@pytest.mark.realtime
def test_frankys_urdf_is_the_one_in_franky_sim(franky_sim):
    """The URDF checked above is the one franky serves as its model."""
    robot = connect(franky_sim.host)
    assert robot.model_urdf == (_franky_sim_assets() / "fr3_clean.urdf").read_text()


# --- the scene contract, the servos, the home view -----------------------------------


@pytest.mark.parametrize("name", TRACKING)
def test_scenes_load_by_contract(name):
    scene = load_scene(name)
    assert scene.joints == tuple(f"joint{i}" for i in range(1, 8))
    assert scene.actuators is not None and scene.missing_actuator is None
    np.testing.assert_array_equal(scene.home, load("fr3").key("home").qpos[:7])
    assert scene.target.kind == {"fr3_sphere": "sphere", "fr3_marker": "marker"}[name]
    model = scene.model
    assert model.opt.timestep == 0.002
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert model.cam_fovy[model.camera("eye").id] == 60
    assert tuple(model.cam_resolution[model.camera("eye").id]) == (640, 480)
    assert model.body("target").mocapid[0] >= 0


def test_velocity_steps_are_tracked():
    """The kv of fr3.xml: a 0.2 rad/s step on one joint at home reaches 95 % of the
    command within 50 ms (fr3.xml's header gives the measured 97 %)."""
    model = load("fr3")
    steps = round(0.050 / model.opt.timestep)
    for joint in joint_ids(model):
        data = home_data(model)
        data.ctrl[:] = 0.0
        data.ctrl[_actuator_of(model, joint)] = 0.2
        for _ in range(steps):
            mujoco.mj_step(model, data)
        assert data.qvel[model.jnt_dofadr[joint]] == pytest.approx(0.2, rel=0.05), joint


def test_gravity_is_compensated_within_the_torque_limits():
    model = load("fr3")
    data = home_data(model)
    data.ctrl[:] = 0.0
    q0 = data.qpos.copy()
    for _ in range(500):  # 1 s at rest command
        mujoco.mj_step(model, data)
    assert np.max(np.abs(data.qpos - q0)) < 1e-6
    assert np.all(np.abs(data.qfrc_gravcomp[:7]) < 0.5 * TAU_MAX)


def test_home_is_inside_the_limits_and_not_singular():
    model = load("fr3")
    data = home_data(model)
    q = data.qpos[:7]
    assert np.all(np.minimum(q - Q_MIN, Q_MAX - q) >= 1.0)
    jac = np.zeros((6, model.nv))
    mujoco.mj_jacSite(model, data, jac[:3], jac[3:], model.site("flange").id)
    assert np.linalg.svd(jac, compute_uv=False)[-1] > 0.1


def test_home_target_is_centred_at_0_8_m_and_seen():
    model = load("fr3_sphere")
    data = home_data(model)
    cam_r, cam_p = optical_pose(model, data, "eye")
    target = data.body("target").xpos
    np.testing.assert_allclose(target, cam_p + TARGET_DISTANCE * cam_r[:, 2], atol=1e-6)
    assert target[2] - 0.05 > 0.3, "above the floor"
    with EyeRenderer(model, camera="eye") as eye:
        image = eye.render(data)
        principal = eye.intrinsics.principal_point
    detection = detect_sphere(image)
    assert detection is not None and not detection.truncated
    assert np.linalg.norm(detection.center - principal) <= 1.0


def test_home_marker_faces_the_camera_upright():
    model = load("fr3_marker")
    data = home_data(model)
    cam_r, cam_p = optical_pose(model, data, "eye")
    body = data.body("target")
    with EyeRenderer(model, camera="eye") as eye:
        image = eye.render(data)
        intrinsics = eye.intrinsics
    size = float(model.numeric("marker_size").data[0])
    corners_world = body.xpos + marker_corners(size) @ body.xmat.reshape(3, 3).T
    expected = intrinsics.project((corners_world - cam_p) @ cam_r)
    detection = detect_marker(image)
    assert detection is not None and not detection.partial
    np.testing.assert_allclose(detection.corners, expected, atol=0.5)
    # Upright: the first corner (top-left as printed) is the top-left one in the image.
    assert np.all(expected[0] < expected[2])
    np.testing.assert_allclose(expected.mean(axis=0), intrinsics.principal_point, atol=0.5)
