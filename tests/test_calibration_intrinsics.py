"""Intrinsic calibration on 20 synthetic views through a distorted lens, and every
refusal."""

import dataclasses
import time

import numpy as np
import pytest

from qp_servo.calibration import (
    BoardRenderer,
    CalibrationBoard,
    CalibrationError,
    calibrate_intrinsics,
    calibration_poses,
    detect_board,
    undistort_points,
)

WIDTH, HEIGHT = 640, 480
K = np.array([[620.0, 0.0, 322.3], [0.0, 615.0, 238.7], [0.0, 0.0, 1.0]])
DIST = np.array([-0.25, 0.08, 0.001, -0.0005, 0.0])


@pytest.fixture(scope="module")
def views():
    """20 views (seed 0): a 0.8 px lens blur and 1 grey level of sensor noise."""
    renderer = BoardRenderer(CalibrationBoard(), K, DIST, (WIDTH, HEIGHT), blur_px=0.8)
    rng = np.random.default_rng(0)
    poses = calibration_poses(renderer, 20, rng)
    detections = [detect_board(renderer.render(p, 1.0, rng), renderer.board) for p in poses]
    return poses, detections


@pytest.fixture(scope="module")
def result(views):
    start = time.perf_counter()
    result = calibrate_intrinsics(views[1])
    print(f"\n20-view calibration: {time.perf_counter() - start:.3f} s\n{result.summary()}")
    return result


@pytest.mark.slow
def test_calibration_recovers_the_camera(result):
    fx, fy, cx, cy = result.K[0, 0], result.K[1, 1], result.K[0, 2], result.K[1, 2]
    assert fx == pytest.approx(K[0, 0], rel=0.002)
    assert fy == pytest.approx(K[1, 1], rel=0.002)
    assert abs(cx - K[0, 2]) < 1.0 and abs(cy - K[1, 2]) < 1.0
    assert result.rms_px <= 0.2
    assert result.image_size == (WIDTH, HEIGHT)
    assert result.K[0, 1] == 0.0 and result.distortion.shape == (5,)
    # OpenCV's own uncertainty agrees: the errors are within 4 standard deviations.
    assert abs(cx - K[0, 2]) < 4 * result.std_devs["cx"]
    assert abs(fx - K[0, 0]) < 4 * result.std_devs["fx"]


def test_estimated_model_undistorts_the_central_80_percent_like_the_true_one(result):
    u, v = np.meshgrid(
        np.linspace(0.1 * WIDTH, 0.9 * WIDTH, 33), np.linspace(0.1 * HEIGHT, 0.9 * HEIGHT, 25)
    )
    grid = np.stack([u.ravel(), v.ravel()], axis=1)
    estimated = undistort_points(grid, result.K, result.distortion)
    true = undistort_points(grid, K, DIST)
    # Seed 0 gives 0.092 px; over seeds 0-11 the median is 0.094 px, the worst 0.19 px
    # (seed 10; 0.149 px for seed 6, under 0.11 px for the other ten).
    assert np.linalg.norm(estimated - true, axis=1).max() < 0.15


def test_board_poses_are_those_of_the_views(views, result):
    poses, _ = views
    assert len(result.camera_T_board) == 20 and result.view_names[0] == "view 0"
    for truth, estimate in zip(poses, result.camera_T_board, strict=True):
        assert np.linalg.norm(truth[:3, 3] - estimate[:3, 3]) < 1e-3  # m
        angle = np.degrees(
            np.arccos(np.clip((np.trace(truth[:3, :3].T @ estimate[:3, :3]) - 1) / 2, -1, 1))
        )
        assert angle < 0.2
    assert result.view_errors_px.shape == (20,) and result.view_errors_px.max() < 0.3
    assert result.outliers == () and result.skipped == {}
    assert result.corner_count > 1000


def test_a_corrupted_view_is_named_an_outlier(views):
    _, detections = views
    rng = np.random.default_rng(1)
    bad = detections[4]
    noisy = dataclasses.replace(
        bad, image_points=bad.image_points + rng.normal(0, 0.8, bad.image_points.shape)
    )
    names = [f"frame_{i:03d}.png" for i in range(20)]
    result = calibrate_intrinsics([*detections[:4], noisy, *detections[5:]], names=names)
    assert result.outliers == ("frame_004.png",)
    assert "frame_004.png" in result.rejected_corners
    assert "outlier views (> 3 x median): frame_004.png" in result.summary()


def test_refuses_too_few_views(views):
    _, detections = views
    with pytest.raises(
        CalibrationError, match=r"^7 usable views, at least 8 needed \(none skipped\)"
    ):
        calibrate_intrinsics(detections[:7])


def test_skips_views_with_too_few_corners_and_refuses_when_too_few_remain(views):
    _, detections = views
    few = [
        dataclasses.replace(
            d, ids=d.ids[:5], image_points=d.image_points[:5], object_points=d.object_points[:5]
        )
        for d in detections[:14]
    ]
    mixed = few + list(detections[14:])  # 6 full views left.
    with pytest.raises(CalibrationError) as refusal:
        calibrate_intrinsics(mixed)
    message = str(refusal.value)
    assert "\n" not in message
    assert message.startswith(
        "6 usable views, at least 8 needed (14 skipped: view 0: 5 corners, fewer than 6;"
    )
    # With enough full views the thin ones are skipped, named, and the rest calibrates.
    result = calibrate_intrinsics(few[:3] + list(detections[3:]))
    assert result.skipped == {f"view {i}": "5 corners, fewer than 6" for i in range(3)}
    assert len(result.view_names) == 17


def test_skips_views_whose_corners_are_on_one_line(views):
    _, detections = views
    d = detections[0]
    rows = d.ids // 11
    row = rows == np.bincount(rows).argmax()  # The row with the most corners.
    line = dataclasses.replace(
        d, ids=d.ids[row], image_points=d.image_points[row], object_points=d.object_points[row]
    )
    assert len(line) >= 6
    result = calibrate_intrinsics([line, *detections[1:]])
    assert result.skipped == {"view 0": "corners on one line"}


def test_refuses_mixed_image_sizes(views):
    _, detections = views
    other = dataclasses.replace(detections[3], image_size=(800, 600))
    with pytest.raises(
        CalibrationError,
        match=r"^the images have different sizes: 640x480 \(view 0\), 800x600 \(view 3\)",
    ):
        calibrate_intrinsics([*detections[:3], other, *detections[4:]])
    with pytest.raises(CalibrationError, match=r"640x480 \(view 0\), 1280x720 \(image_size\)"):
        calibrate_intrinsics(detections, image_size=(1280, 720))


def test_refuses_a_board_that_matches_nothing():
    blank = np.full((HEIGHT, WIDTH), 128, np.uint8)
    detections = [detect_board(blank) for _ in range(10)]
    assert detections == [None] * 10
    with pytest.raises(
        CalibrationError, match=r"^no board corner found in any of the 10 images: check the board's"
    ):
        calibrate_intrinsics(detections)


def test_views_without_a_board_are_skipped_by_name(views):
    _, detections = views
    result = calibrate_intrinsics([None, *detections[1:]], names=[f"img{i}" for i in range(20)])
    assert result.skipped == {"img0": "no board found"}
    with pytest.raises(CalibrationError, match="3 names for 20 detections"):
        calibrate_intrinsics(detections, names=["a", "b", "c"])


def test_refuses_copies_of_one_view_naming_them(views):
    """Twelve copies of one image (a camera that never moved): one board pose, whose
    calibration would trade the focal length against the distortion freely."""
    _, detections = views
    with pytest.raises(CalibrationError) as refusal:
        calibrate_intrinsics([detections[0]] * 12)
    message = str(refusal.value)
    assert "\n" not in message
    assert message.startswith("1 usable views, at least 8 needed (11 skipped: view 1: ")
    assert "the same board pose as view 0" in message


def test_near_copies_are_skipped_by_name_and_the_rest_calibrates(views):
    """A copy whose corners moved by 0.3 px (sensor noise on a still camera) is the
    same pose; distinct views are kept."""
    _, detections = views
    rng = np.random.default_rng(5)
    jittered = dataclasses.replace(
        detections[2], image_points=detections[2].image_points + rng.normal(0, 0.3, (1, 2))
    )
    result = calibrate_intrinsics([*detections[:10], jittered, detections[4]])
    assert set(result.skipped) == {"view 10", "view 11"}
    assert result.skipped["view 10"].startswith("the same board pose as view 2")
    assert result.skipped["view 11"].startswith("the same board pose as view 4")
    assert len(result.view_names) == 10


def test_reports_the_image_coverage_and_names_the_uncovered_corners(views, result):
    """The 20 bench views (seed 0) reach three corners of the image, not the top
    right; the same views without their corners left of x = 100 px leave the two left
    corners uncovered too."""
    assert result.coverage.uncovered_corners == ("top-right",)
    assert result.coverage.fraction > 0.9
    assert "image corners 3 of 4 (uncovered: top-right)" in result.summary()
    _, detections = views
    cropped = []
    for d in detections:
        keep = d.image_points[:, 0] > 100.0
        cropped.append(
            dataclasses.replace(
                d,
                ids=d.ids[keep],
                image_points=d.image_points[keep],
                object_points=d.object_points[keep],
            )
        )
    narrow = calibrate_intrinsics(cropped)
    assert narrow.coverage.uncovered_corners == ("top-left", "top-right", "bottom-left")
    assert "uncovered: top-left, top-right, bottom-left" in narrow.summary()
    warning = narrow.coverage.corner_warning()
    assert "top-left, top-right, bottom-left corners (64 x 48 px each)" in warning
    assert narrow.coverage.fraction < result.coverage.fraction
