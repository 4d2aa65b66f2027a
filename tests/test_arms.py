"""The Franka Emika Panda and UR5e scenes: their kinematics against the published DH
tables, and the scene contract every tracking scene meets (eye camera, mocap target,
keyframe `home`, one gravity-compensated velocity servo per hinge joint).

The scenes are loaded with MuJoCo directly: nothing here names a joint or a body of a
particular arm; the controlled joints are every hinge/slide joint of the model.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from qp_servo.camera import CameraIntrinsics
from qp_servo.rendering.renderer import EyeRenderer
from qp_servo.scene.files import scene_path
from qp_servo.targets.sphere.detection import detect_sphere
from qp_servo.targets.sphere.geometry import sphere_image

# Franka Control Interface documentation, "Robot and interface specifications",
# Denavit-Hartenberg parameters of the Panda (FER), modified (Craig) convention:
# rows (a_{i-1}, d_i, alpha_{i-1}), T_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(q_i) Tz(d_i);
# the flange is Tz(0.107) in frame {7}.
PANDA_DH = [
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -np.pi / 2),
    (0.0, 0.316, np.pi / 2),
    (0.0825, 0.0, np.pi / 2),
    (-0.0825, 0.384, -np.pi / 2),
    (0.0, 0.0, np.pi / 2),
    (0.088, 0.0, np.pi / 2),
]
PANDA_FLANGE_D = 0.107

# Universal Robots, "DH parameters for calculations of kinematics and dynamics", UR5e,
# standard convention: rows (a_i, d_i, alpha_i), T_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i);
# the flange is frame {6}.
UR5E_DH = [
    (0.0, 0.1625, np.pi / 2),
    (-0.425, 0.0, 0.0),
    (-0.3922, 0.0, 0.0),
    (0.0, 0.1333, np.pi / 2),
    (0.0, 0.0997, -np.pi / 2),
    (0.0, 0.0996, 0.0),
]

ARMS = ["panda", "ur5e"]
TRACKING = {"panda": "panda_sphere", "ur5e": "ur5e_sphere"}
ALL_SCENES = ARMS + list(TRACKING.values())
TARGET_DISTANCE = 0.8  # m, along the optical axis at home.
SPHERE_RADIUS = 0.05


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


def panda_fk(q: np.ndarray) -> np.ndarray:
    pose = np.eye(4)
    for (a, d, alpha), qi in zip(PANDA_DH, q, strict=True):
        pose = pose @ rot_x(alpha) @ trans(a, 0, 0) @ rot_z(qi) @ trans(0, 0, d)
    return pose @ trans(0, 0, PANDA_FLANGE_D)


def ur5e_fk(q: np.ndarray) -> np.ndarray:
    pose = np.eye(4)
    for (a, d, alpha), qi in zip(UR5E_DH, q, strict=True):
        pose = pose @ rot_z(qi) @ trans(0, 0, d) @ trans(a, 0, 0) @ rot_x(alpha)
    return pose


FK = {"panda": panda_fk, "ur5e": ur5e_fk}


def load(name: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(scene_path(name)))


def controlled_joints(model: mujoco.MjModel) -> np.ndarray:
    """Ids of every hinge or slide joint (mocap bodies carry none; free joints excluded)."""
    kinds = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    return np.array([j for j in range(model.njnt) if int(model.jnt_type[j]) in kinds], dtype=int)


def home_data(model: mujoco.MjModel) -> mujoco.MjData:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    return data


@pytest.fixture(scope="module", params=ALL_SCENES)
def any_scene(request):
    return request.param, load(request.param)


@pytest.fixture(scope="module", params=list(TRACKING.values()))
def tracking(request):
    return load(request.param)


def test_scene_contract(any_scene):
    name, model = any_scene
    assert model.opt.timestep == 0.002
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "eye") >= 0
    cam = model.camera("eye")
    assert model.cam_fovy[cam.id] == 60
    assert tuple(model.cam_resolution[cam.id]) == (640, 480)
    joints = controlled_joints(model)
    last = model.site("flange").bodyid[0]
    assert last == model.jnt_bodyid[joints[-1]], "the flange is on the last link"
    assert last not in model.body_parentid[1:], "the last link has no child"
    assert cam.bodyid[0] == last, "the camera is on the last link"
    assert model.key("home").qpos.shape == (model.nq,)

    assert len(joints) == {"panda": 7, "ur5e": 6}[name.split("_")[0]]
    assert model.nu == len(joints)
    for act in range(model.nu):
        assert model.actuator_trntype[act] == mujoco.mjtTrn.mjTRN_JOINT
        assert model.actuator_gaintype[act] == mujoco.mjtGain.mjGAIN_FIXED
        assert model.actuator_biastype[act] == mujoco.mjtBias.mjBIAS_AFFINE
        kv = model.actuator_gainprm[act, 0]
        np.testing.assert_array_equal(model.actuator_biasprm[act, :3], [0, 0, -kv])  # velocity
        assert model.actuator_ctrllimited[act] and model.actuator_forcelimited[act]
        low, high = model.actuator_ctrlrange[act]
        assert 0 < high == -low <= 1.5
    # One servo per controlled joint, every controlled joint servoed.
    assert sorted(model.actuator_trnid[:, 0]) == sorted(joints)

    # Gravity is compensated through the actuators and counts against the torque limit.
    arm_bodies = {model.jnt_bodyid[j] for j in joints}
    assert all(model.body_gravcomp[b] == 1 for b in arm_bodies)
    for act in range(model.nu):
        joint = model.actuator_trnid[act, 0]
        assert model.jnt_actgravcomp[joint] and model.jnt_actfrclimited[joint]
        np.testing.assert_array_equal(model.jnt_actfrcrange[joint], model.actuator_forcerange[act])


def test_tracking_scene_has_the_target_and_the_shared_world(tracking):
    target = tracking.body("target")
    assert target.mocapid[0] >= 0
    sphere = tracking.geom(int(target.geomadr[0]))
    assert sphere.type[0] == mujoco.mjtGeom.mjGEOM_SPHERE
    assert sphere.size[0] == SPHERE_RADIUS
    np.testing.assert_allclose(sphere.rgba, [0.85, 0.05, 0.05, 1], atol=1e-7)  # float32
    assert sphere.contype[0] == 0 and sphere.conaffinity[0] == 0

    # Same world as the Puma's sphere_tracking.xml: visual settings, lights, floor.
    puma = load("sphere_tracking")
    for group in ("quality", "global_", "headlight"):
        ours, theirs = getattr(tracking.vis, group), getattr(puma.vis, group)
        for field in dir(theirs):
            if not field.startswith("_"):
                np.testing.assert_array_equal(getattr(ours, field), getattr(theirs, field))
    assert tracking.nlight == puma.nlight
    for light in ("key", "fill"):
        for field in ("pos", "dir", "diffuse", "castshadow"):
            np.testing.assert_array_equal(
                getattr(tracking.light(light), field), getattr(puma.light(light), field)
            )
    np.testing.assert_array_equal(tracking.geom("floor").size, puma.geom("floor").size)


@pytest.mark.parametrize("arm", ARMS)
def test_flange_matches_published_dh(arm):
    model = load(arm)
    data = mujoco.MjData(model)
    joints = controlled_joints(model)
    low, high = model.jnt_range[joints].T
    rng = np.random.default_rng(20240607)
    for _ in range(20):
        q = rng.uniform(low, high)
        data.qpos[model.jnt_qposadr[joints]] = q
        mujoco.mj_kinematics(model, data)
        expected = FK[arm](q)
        np.testing.assert_allclose(data.site("flange").xpos, expected[:3, 3], atol=1e-9)
        np.testing.assert_allclose(
            data.site("flange").xmat.reshape(3, 3), expected[:3, :3], atol=1e-9
        )


@pytest.mark.parametrize("arm", ARMS)
def test_home_is_inside_the_limits_and_not_singular(arm):
    model = load(arm)
    data = home_data(model)
    joints = controlled_joints(model)
    q = data.qpos[model.jnt_qposadr[joints]]
    low, high = model.jnt_range[joints].T
    assert np.all(np.minimum(q - low, high - q) >= 0.3)
    jac = np.zeros((6, model.nv))
    mujoco.mj_jacSite(model, data, jac[:3], jac[3:], model.site("flange").id)
    assert np.linalg.svd(jac, compute_uv=False)[-1] > 0.1
    # The tracking scene has the arm file's keyframe.
    np.testing.assert_array_equal(load(TRACKING[arm]).key("home").qpos, model.key("home").qpos)


def test_home_target_is_centred_at_0_8_m(tracking):
    data = home_data(tracking)
    cam = data.cam("eye")
    r_mj = cam.xmat.reshape(3, 3)
    forward, up = -r_mj[:, 2], r_mj[:, 1]
    assert abs(forward[2]) < 1e-6 and up[2] > 0.999, "looking horizontally, upright"
    target = data.body("target").xpos
    np.testing.assert_allclose(target, cam.xpos + TARGET_DISTANCE * forward, atol=1e-3)
    np.testing.assert_allclose(tracking.key("home").mpos.ravel(), target, atol=1e-12)

    with EyeRenderer(tracking, camera="eye") as eye:
        image = eye.render(data)
        intrinsics: CameraIntrinsics = eye.intrinsics
    detection = detect_sphere(image)
    assert detection is not None and not detection.truncated
    assert np.linalg.norm(detection.center - intrinsics.principal_point) <= 2.0
    # Unobstructed: the whole silhouette is there (the rendered mesh is ~0.8 % smaller).
    optical = np.diag([1.0, -1.0, -1.0]) @ r_mj.T @ (target - cam.xpos)
    expected = sphere_image(optical, SPHERE_RADIUS, intrinsics).area
    assert detection.area_px == pytest.approx(expected, rel=0.03)


@pytest.mark.parametrize("arm", ARMS)
def test_velocity_steps_are_tracked(arm):
    model = load(arm)
    joints = controlled_joints(model)
    steps = round(0.050 / model.opt.timestep)
    for joint in joints:
        (act,) = np.flatnonzero(model.actuator_trnid[:, 0] == joint)
        data = home_data(model)
        data.ctrl[:] = 0.0
        data.ctrl[act] = 0.2
        for _ in range(steps):
            mujoco.mj_step(model, data)
        dof = model.jnt_dofadr[joint]
        name = model.joint(joint).name
        assert data.qvel[dof] == pytest.approx(0.2, rel=0.05), name


@pytest.mark.parametrize("arm", ARMS)
def test_gravity_is_compensated_within_the_torque_limits(arm):
    model = load(arm)
    data = home_data(model)
    q0 = data.qpos.copy()
    data.ctrl[:] = 0.0
    for _ in range(round(1.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    assert np.max(np.abs(data.qpos - q0)) < 1e-3
    # The compensation is really applied by the actuators, unsaturated.
    assert np.max(np.abs(data.qfrc_gravcomp)) > 1.0
    dofs = model.jnt_dofadr[model.actuator_trnid[:, 0]]
    limit = model.jnt_actfrcrange[model.actuator_trnid[:, 0], 1]
    assert np.all(np.abs(data.qfrc_actuator[dofs]) < 0.5 * limit)
