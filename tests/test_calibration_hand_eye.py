"""Hand-eye calibration: the mount from rendered, detected board views, and the
refusal of degenerate motion sets."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from qp_servo.calibration import (
    METHODS,
    BoardRenderer,
    CalibrationBoard,
    CalibrationError,
    calibrate_hand_eye,
    detect_board,
    estimate_board_pose,
    hand_eye_poses,
)
from qp_servo.calibration.hand_eye import axis_spread
from qp_servo.calibration.transforms import difference, invert, pose

K = np.array([[620.0, 0.0, 322.3], [0.0, 615.0, 238.7], [0.0, 0.0, 1.0]])
DIST = np.array([-0.25, 0.08, 0.001, -0.0005, 0.0])
#: The true mount: optical frame to flange, 30/-50/80 mm off, turned ~81 deg.
FLANGE_T_CAMERA = pose(np.array([0.1, -0.2, 1.4]), [0.03, -0.05, 0.08])
#: The board, fixed in the base frame, face up (its z, into the board, points down).
BASE_T_BOARD = pose(np.array([np.pi, 0.0, 0.3]), [0.6, 0.1, 0.0])


@pytest.fixture(scope="module")
def poses():
    """12 poses: flange poses from the true mount, board poses from rendered,
    detected images (true intrinsics, 0.8 px blur, 1 grey level of noise)."""
    renderer = BoardRenderer(CalibrationBoard(), K, DIST, (640, 480), blur_px=0.8)
    rng = np.random.default_rng(0)
    flanges, boards = [], []
    for camera_T_board in hand_eye_poses(renderer, 12, rng):
        flanges.append(BASE_T_BOARD @ invert(camera_T_board) @ invert(FLANGE_T_CAMERA))
        detection = detect_board(renderer.render(camera_T_board, 1.0, rng), renderer.board)
        boards.append(estimate_board_pose(detection, K, DIST).camera_T_board)
    return flanges, boards


@pytest.mark.slow
def test_mount_within_a_millimetre_and_a_tenth_of_a_degree(poses):
    result = calibrate_hand_eye(*poses)
    print("\n" + result.summary())  # Shown with pytest -s.
    translation_mm, rotation_deg = difference(FLANGE_T_CAMERA, result.flange_T_camera)
    # Measured: 0.060 mm, 0.0045 deg (horaud, chosen); every method within 0.13 mm.
    assert translation_mm < 1.0 and rotation_deg < 0.1
    assert set(result.estimates) == set(METHODS) and result.method in METHODS
    for estimate in result.estimates.values():
        assert difference(FLANGE_T_CAMERA, estimate.flange_T_camera)[0] < 1.0
    chosen = result.estimates[result.method]
    assert chosen.residual_translation_rms_mm == min(
        e.residual_translation_rms_mm for e in result.estimates.values()
    )
    assert result.spread_mm < 0.5 and result.spread_deg < 0.05
    assert difference(BASE_T_BOARD, result.base_T_board)[0] < 1.0


def test_residuals_cover_every_pair_and_are_small(poses):
    result = calibrate_hand_eye(*poses)
    assert result.pairs.shape == (66, 2) and tuple(result.pairs[0]) == (0, 1)
    assert result.residual_translation_mm.shape == result.residual_rotation_deg.shape == (66,)
    assert np.sqrt(np.mean(result.residual_translation_mm**2)) < 0.5
    assert result.residual_rotation_deg.max() < 0.1
    assert result.pose_translation_mm.shape == (12,) and result.pose_translation_mm.max() < 0.5
    assert result.axis_spread > 0.3 and result.max_angle_mismatch_deg < 0.1
    # An exact mount leaves exact poses with zero residual.
    exact_boards = [invert(f @ FLANGE_T_CAMERA) @ BASE_T_BOARD for f in poses[0]]
    exact = calibrate_hand_eye(poses[0], exact_boards)
    assert difference(FLANGE_T_CAMERA, exact.flange_T_camera)[0] < 1e-6
    assert exact.residual_translation_mm.max() < 1e-6


def test_refuses_too_few_poses(poses):
    flanges, boards = poses
    with pytest.raises(
        CalibrationError, match=r"^4 poses, at least 5 needed for a hand-eye calibration"
    ):
        calibrate_hand_eye(flanges[:4], boards[:4])


def test_refuses_rotations_about_one_axis():
    """A flange that only turns about its own z (and translates): the mount's z offset
    is unobservable, whatever OpenCV would return."""
    rng = np.random.default_rng(2)
    start = pose(np.array([np.pi, 0.0, 0.0]), [0.5, 0.0, 0.6])
    flanges = [
        start @ pose(np.array([0.0, 0.0, angle]), rng.uniform(-0.1, 0.1, 3))
        for angle in np.deg2rad([0, 25, -30, 50, 70, -60])
    ]
    boards = [invert(f @ FLANGE_T_CAMERA) @ BASE_T_BOARD for f in flanges]
    with pytest.raises(
        CalibrationError, match=r"about nearly one axis \(axis spread 0\.000 < 0\.1\)"
    ):
        calibrate_hand_eye(flanges, boards)


def test_refuses_a_flange_that_barely_rotates():
    flanges = [pose(np.array([0.0, 0.0, 0.001 * i]), [0.1 * i, 0.0, 0.5]) for i in range(6)]
    boards = [invert(f @ FLANGE_T_CAMERA) @ BASE_T_BOARD for f in flanges]
    with pytest.raises(CalibrationError, match="the flange barely rotates"):
        calibrate_hand_eye(flanges, boards)


def test_refuses_mispaired_poses_and_malformed_input(poses):
    flanges, boards = poses
    shuffled = boards[1:] + boards[:1]
    with pytest.raises(CalibrationError, match="paired wrongly"):
        calibrate_hand_eye(flanges, shuffled)
    with pytest.raises(CalibrationError, match="12 flange poses but 11 board poses"):
        calibrate_hand_eye(flanges, boards[:11])
    sheared = [b.copy() for b in boards]
    sheared[3][0, 1] += 0.01
    with pytest.raises(CalibrationError, match=r"camera_T_board\[3\] is not a rigid transform"):
        calibrate_hand_eye(flanges, sheared)
    with pytest.raises(CalibrationError, match=r"base_T_flange\[0\] must be a 4x4"):
        calibrate_hand_eye([np.eye(3)] + flanges[1:], boards)


def test_axis_spread_is_sin_half_angle_for_two_axes():
    phi = np.deg2rad(30.0)
    about = [np.array([0.0, 0.0, 1.0]), np.array([np.sin(phi), 0.0, np.cos(phi)])]
    rotations = [Rotation.from_rotvec(0.5 * a * s).as_matrix() for a in about for s in (1, -1)]
    spread, count = axis_spread(rotations)
    assert count == 4 and spread == pytest.approx(np.sin(phi / 2), abs=1e-9)
    assert axis_spread([Rotation.from_rotvec([0, 0, 0.5]).as_matrix()] * 3)[0] == pytest.approx(
        0.0, abs=1e-9
    )


def test_a_view_with_a_corrupted_pose_is_named_and_dropped(poses):
    """One flange pose 1 m off along x (a typo, a stale reading): without it the
    mount is the clean set's; the view is named, not silently averaged in."""
    flanges, boards = poses
    corrupted = [f.copy() for f in flanges]
    corrupted[4][0, 3] += 1.0
    names = [f"view_{i:03d}.png" for i in range(12)]
    result = calibrate_hand_eye(corrupted, boards, names=names)
    assert list(result.dropped) == ["view_004.png"]
    assert "inconsistent" in result.dropped["view_004.png"]
    assert result.view_names == tuple(n for n in names if n != "view_004.png")
    assert result.pose_translation_mm.shape == (11,)
    translation_mm, rotation_deg = difference(FLANGE_T_CAMERA, result.flange_T_camera)
    assert translation_mm < 1.0 and rotation_deg < 0.1
    assert "dropped view_004.png" in result.summary()
    # The clean set drops nothing.
    assert calibrate_hand_eye(flanges, boards).dropped == {}


def test_an_absurd_pose_is_refused_naming_the_view(poses):
    flanges, boards = poses
    corrupted = [f.copy() for f in flanges]
    corrupted[7][1, 3] = 1e300
    with pytest.raises(CalibrationError, match=r"^pose 7: base_T_flange is 1e\+300 m from"):
        calibrate_hand_eye(corrupted, boards)


def test_residuals_beyond_the_bound_are_refused(poses):
    """Every flange pose 20 mm off at random: no single view stands out, and the
    residuals say the data cannot give a mount to trust."""
    flanges, boards = poses
    rng = np.random.default_rng(3)
    noisy = [pose(f[:3, :3], f[:3, 3] + rng.normal(0.0, 0.02, 3)) for f in flanges]
    with pytest.raises(CalibrationError, match=r"AX = XB residuals of .* RMS [0-9.]+ mm"):
        calibrate_hand_eye(noisy, boards)
    with pytest.raises(CalibrationError, match=r"more than 0\.01 mm"):
        calibrate_hand_eye(flanges, boards, max_residual_mm=0.01)


def test_a_method_opencv_cannot_run_is_dropped_and_named():
    """A flange that turns about its own origin (no translation): Andreff's linear
    system leaves its rotation null and OpenCV raises; the other methods solve it."""
    rng = np.random.default_rng(0)
    flanges = [pose(rng.normal(0.0, 0.3, 3), [0.5, 0.1, 0.5]) for _ in range(8)]
    boards = [invert(f @ FLANGE_T_CAMERA) @ BASE_T_BOARD for f in flanges]
    result = calibrate_hand_eye(flanges, boards)
    assert set(result.failed_methods) == {"andreff"}
    assert "determinant(R) is null" in result.failed_methods["andreff"]
    assert set(result.estimates) == set(METHODS) - {"andreff"}
    assert difference(FLANGE_T_CAMERA, result.flange_T_camera)[0] < 1e-6
    assert "andreff failed" in result.summary()


def test_a_method_that_fails_without_raising_is_named_and_opencv_prints_nothing(capfd):
    """Small rotations (~5 deg): Tsai-Lenz logs 'not enough informative motions' on
    stderr and returns the identity; it is left out and named, and stderr stays clean
    (the command's one error line is the only one)."""
    rng = np.random.default_rng(0)
    boards = [
        pose(rng.normal(0.0, 0.05, 3), [0.0, 0.0, 0.5] + rng.normal(0.0, 0.05, 3)) for _ in range(8)
    ]
    flanges = [BASE_T_BOARD @ invert(c) @ invert(FLANGE_T_CAMERA) for c in boards]
    result = calibrate_hand_eye(flanges, boards)
    assert "tsai" in result.failed_methods and "tsai" not in result.estimates
    assert "identity" in result.failed_methods["tsai"]
    assert result.spread_mm < 1e-3
    assert difference(FLANGE_T_CAMERA, result.flange_T_camera)[0] < 1e-6
    assert capfd.readouterr().err == ""
