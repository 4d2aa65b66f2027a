"""The simulated acquisition: the board rendered where the code says it is, the views'
poses, the camera's inverse kinematics, poses.json, determinism, and an end-to-end
calibration of the free camera (fast: no inverse kinematics)."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from qp_servo.acquisition import (
    TRUTH_INTRINSICS,
    TRUTH_MOUNT,
    board_model,
    collect_views,
    intrinsics_errors,
    mount_error,
    visible_fraction,
)
from qp_servo.calibration import (
    CalibrationBoard,
    CalibrationError,
    detect_board,
    estimate_board_pose,
    load_mount,
)
from qp_servo.calibration.coverage import image_coverage
from qp_servo.calibration.dataset import POSES_FILE, View, load_poses, read_image, save_poses
from qp_servo.calibration.folder import folder_hand_eye, folder_intrinsics
from qp_servo.calibration.transforms import difference, invert, pose
from qp_servo.camera import CameraIntrinsics, optical_pose
from qp_servo.lens import Lens
from qp_servo.rendering.renderer import EyeRenderer
from qp_servo.robots.inverse_kinematics import (
    POSITION_TOLERANCE_M,
    ROTATION_TOLERANCE_RAD,
    CameraPoseIK,
)
from qp_servo.scene import load_scene, reset_to_home
from qp_servo.scene.files import scenes_dir

BOARD = CalibrationBoard()


@pytest.fixture(scope="module")
def fr3():
    return load_scene("fr3_sphere")


def test_the_rendered_board_is_where_the_code_puts_it(fr3):
    """The board's pose from its detected corners (true pinhole intrinsics) is the pose
    board_model placed it at: MuJoCo's texture mapping and the board frame agree."""
    model, world_T_board = board_model(fr3, BOARD, 0.25)
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "target") < 0
    data = mujoco.MjData(model)
    reset_to_home(model, data)
    with EyeRenderer(model, camera=fr3.camera) as eye:
        image = eye.render(data)
    detection = detect_board(image, BOARD)
    assert len(detection) == BOARD.corner_count
    K = CameraIntrinsics.from_model(model, fr3.camera).matrix
    K[:2, 2] -= 0.5  # OpenCV's convention.
    seen = estimate_board_pose(detection, K, None)
    rotation, position = optical_pose(model, data, fr3.camera)
    truth = invert(pose(rotation, position)) @ world_T_board
    translation_mm, angle_deg = difference(truth, seen.camera_T_board)
    assert translation_mm < 0.2 and angle_deg < 0.05
    assert seen.rms_px < 0.2


def test_inverse_kinematics_reaches_a_pose_and_gives_up_on_an_unreachable_one(fr3):
    """The acquisition's IK (mink's, within the joint limits): a view near home is
    reached to its tolerances, one 5 m away is not."""
    kinematics = fr3.kinematics(kinematic=True)
    ik = CameraPoseIK(kinematics, fr3.home, margin=0.0)
    rotation, position = kinematics.camera_pose(fr3.home)
    goal = pose(np.array([0.2, -0.1, 0.3]), [0.03, -0.04, 0.05])
    goal_rotation, goal_position = rotation @ goal[:3, :3], position + rotation @ goal[:3, 3]
    q = ik.solve(goal_rotation, goal_position, fr3.home, 300)
    assert q is not None
    reached_rotation, reached_position = kinematics.camera_pose(q)
    np.testing.assert_allclose(reached_position, goal_position, atol=POSITION_TOLERANCE_M)
    angle = np.arccos(np.clip((np.trace(reached_rotation.T @ goal_rotation) - 1) / 2, -1, 1))
    assert angle < ROTATION_TOLERANCE_RAD
    limits = kinematics.limits
    assert np.all(q >= limits.q_min) and np.all(q <= limits.q_max)
    assert ik.solve(rotation, position + [5.0, 0, 0], fr3.home, 300) is None


def test_visible_fraction_counts_corners_inside_the_image():
    lens = Lens.from_intrinsics(CameraIntrinsics.from_fovy(640, 480, 60.0), (-0.25, 0.08, 0, 0))
    ahead = pose(np.zeros(3), [-0.12, -0.09, 0.3])  # Centred, 0.3 m ahead.
    assert visible_fraction(lens, BOARD, ahead) == 1.0
    aside = pose(np.zeros(3), [0.05, -0.09, 0.3])  # Its left part past the image's right.
    assert 0.0 < visible_fraction(lens, BOARD, aside) < 1.0
    behind = pose(np.zeros(3), [-0.12, -0.09, -0.3])
    assert visible_fraction(lens, BOARD, behind) == 0.0


@pytest.mark.slow
def test_collect_writes_the_folder_and_the_truth(fr3, tmp_path):
    """Two views on the FR3: poses.json names the flange in the base, each pose is
    the flange's, the truth mount is scenes/fr3_eye_mount.json; the same seed gives
    the same folder, bit for bit."""
    distortion = (-0.25, 0.08, 0.001, -0.0005)
    first = collect_views(fr3, 2, tmp_path / "a", distortion, seed=3)
    again = collect_views(fr3, 2, tmp_path / "b", distortion, seed=3)
    poses = load_poses(tmp_path / "a" / POSES_FILE)
    assert (poses.parent, poses.base, poses.board) == ("flange", "base", BOARD)
    assert [v.image for v in poses.views] == ["view_000.png", "view_001.png"]
    for name in ("view_000.png", "view_001.png", POSES_FILE):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    assert np.all(first.visible >= 0.45) and again.attempts == first.attempts
    shipped = load_mount(scenes_dir() / "fr3_eye_mount.json")
    truth = load_mount(tmp_path / "a" / TRUTH_MOUNT)
    assert truth.parent == "flange"
    np.testing.assert_allclose(truth.parent_T_camera, shipped.parent_T_camera, atol=1e-9)
    lens = Lens.load(tmp_path / "a" / TRUTH_INTRINSICS)
    assert lens.distortion == (*distortion, 0.0) and lens.fx == pytest.approx(415.692, abs=1e-3)
    image = read_image(tmp_path / "a" / "view_000.png")
    assert image.shape == (480, 640, 3) and detect_board(image, BOARD) is not None
    # The coverage is that of the corners detected in the written images.
    detected = [detect_board(read_image(tmp_path / "a" / n), BOARD) for n in first.images]
    expected = image_coverage([d.image_points for d in detected], (640, 480))
    np.testing.assert_array_equal(first.coverage.cells, expected.cells)
    assert 0 < first.coverage.fraction < 1


@pytest.mark.slow
def test_free_camera_acquisition_calibrates_end_to_end(tmp_path):
    """12 views with a free camera: intrinsics and mount from the folder, against the
    truth (the camera's mocap body is the parent, the world the base)."""
    scene = load_scene("free_camera_sphere", robot="free-camera")
    acquisition = collect_views(scene, 12, tmp_path, (-0.25, 0.08, 0.001, -0.0005), seed=0)
    assert (acquisition.parent, acquisition.base) == ("camera_rig", "world")
    found = folder_intrinsics(tmp_path, BOARD).result
    K = found.K
    lens = Lens(640, 480, K[0, 0], K[1, 1], K[0, 2] + 0.5, K[1, 2] + 0.5, tuple(found.distortion))
    errors = intrinsics_errors(lens, acquisition.lens)
    assert abs(errors["fx_error_pct"]) < 0.2 and abs(errors["cx_error_px"]) < 1.0
    assert found.rms_px < 0.2
    mount = folder_hand_eye(tmp_path, lens.K_opencv, np.array(lens.distortion), lens.size, BOARD)
    translation_mm, angle_deg = mount_error(
        mount.result.flange_T_camera, acquisition.parent_T_camera
    )
    assert translation_mm < 1.0 and angle_deg < 0.1


def test_poses_file_round_trip_and_refusals(tmp_path):
    views = [View("a.png", pose(np.array([0.1, 0.2, 0.3]), [0.4, 0.5, 0.6]))]
    save_poses(tmp_path / POSES_FILE, "flange", "base", views)
    loaded = load_poses(tmp_path / POSES_FILE)
    assert loaded.board is None and loaded.views[0].image == "a.png"
    np.testing.assert_allclose(loaded.views[0].base_T_parent, views[0].base_T_parent)
    data = json.loads((tmp_path / POSES_FILE).read_text())
    for change, fragment in [
        ({"parent": ""}, "field 'parent' must be a non-empty string"),
        ({"views": []}, "field 'views' must be a non-empty list"),
        ({"views": [data["views"][0]] * 2}, "image a.png is listed twice"),
        ({"board": {"squares_x": 2}}, "field 'board'"),
    ]:
        (tmp_path / "bad.json").write_text(json.dumps(data | change))
        with pytest.raises(CalibrationError, match=fragment):
            load_poses(tmp_path / "bad.json")
    data["views"][0]["base_T_parent"][0][0] = 2.0
    (tmp_path / "bad.json").write_text(json.dumps(data))
    with pytest.raises(CalibrationError, match="not a rigid transform"):
        load_poses(tmp_path / "bad.json")
