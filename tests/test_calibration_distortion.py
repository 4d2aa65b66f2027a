"""OpenCV's distortion model: points both ways, the remap maps, and a distorted render
whose detected corners, undistorted with the true model, fall on the ideal projections."""

import cv2
import numpy as np
import pytest

from qp_servo.calibration import (
    BoardRenderer,
    CalibrationBoard,
    CalibrationError,
    apply_distortion_maps,
    detect_board,
    distort_image,
    distort_points,
    distortion_maps,
    ideal_render_camera,
    undistort_points,
)
from qp_servo.calibration.transforms import pose

WIDTH, HEIGHT = 640, 480
K = np.array([[620.0, 0.0, 322.3], [0.0, 615.0, 238.7], [0.0, 0.0, 1.0]])
DIST = np.array([-0.25, 0.08, 0.001, -0.0005, 0.0])


def pixel_grid(step: int = 16) -> np.ndarray:
    u, v = np.meshgrid(np.arange(0, WIDTH, step, float), np.arange(0, HEIGHT, step, float))
    return np.stack([u.ravel(), v.ravel()], axis=1)


def test_undistort_inverts_distort_over_the_whole_image():
    distorted = pixel_grid()
    ideal = undistort_points(distorted, K, DIST)
    # Barrel distortion: the ideal positions spread beyond the image.
    assert ideal[:, 0].min() < -30 and ideal[:, 0].max() > WIDTH + 15
    np.testing.assert_allclose(distort_points(ideal, K, DIST), distorted, atol=1e-6)


def test_undistort_converges_where_opencvs_default_five_iterations_do_not():
    corner = np.array([[0.0, 0.0]])
    default = cv2.undistortPoints(corner.reshape(1, 1, 2), K, DIST, P=K).reshape(1, 2)
    ours = undistort_points(corner, K, DIST)
    assert np.abs(distort_points(ours, K, DIST) - corner).max() < 1e-6
    assert np.abs(distort_points(default, K, DIST) - corner).max() > 1e-3


def test_points_keep_their_shape_and_no_distortion_is_the_identity():
    points = np.array([[[10.0, 20.0], [300.5, 200.25]]])
    assert distort_points(points, K, DIST).shape == (1, 2, 2)
    np.testing.assert_allclose(undistort_points(points, K, None), points, atol=1e-9)
    np.testing.assert_allclose(distort_points(points, K, np.zeros(4)), points, atol=1e-9)
    with pytest.raises(CalibrationError, match=r"\(\.\.\., 2\)"):
        undistort_points(np.zeros((3, 3)), K, DIST)
    with pytest.raises(CalibrationError, match="4 or 5 coefficients"):
        distort_points(points, K, np.zeros(3))
    with pytest.raises(CalibrationError, match="rational"):
        distort_points(points, K, np.r_[DIST, 0.1, 0, 0])


def test_maps_send_each_distorted_pixel_to_its_ideal_position():
    source_K, source_size = ideal_render_camera(K, DIST, (WIDTH, HEIGHT))
    maps = distortion_maps(K, DIST, (WIDTH, HEIGHT), source_K, source_size)
    assert maps.size == (WIDTH, HEIGHT) and maps.source_size == source_size
    grid = pixel_grid(37).astype(int)
    sources = np.column_stack(
        [maps.map_x[grid[:, 1], grid[:, 0]], maps.map_y[grid[:, 1], grid[:, 0]]]
    )
    # A source pixel of the wider render, seen by the distorted camera: back to the grid.
    ideal = sources - source_K[:2, 2] + K[:2, 2]
    np.testing.assert_allclose(distort_points(ideal, K, DIST), grid, atol=1e-3)
    # The wider render covers every source, with room for bilinear interpolation.
    assert maps.map_x.min() >= 0 and maps.map_x.max() <= source_size[0] - 2
    assert maps.map_y.min() >= 0 and maps.map_y.max() <= source_size[1] - 2
    assert source_size[0] > WIDTH + 60 and source_size[1] > HEIGHT + 40


def test_ideal_render_camera_without_distortion_only_adds_the_border():
    source_K, size = ideal_render_camera(K, None, (WIDTH, HEIGHT), border_px=2)
    assert size == (WIDTH + 4, HEIGHT + 4)
    np.testing.assert_allclose(source_K[:2, 2], K[:2, 2] + 2)


def test_distort_image_moves_a_dot_where_the_lens_puts_it():
    ideal = np.zeros((HEIGHT, WIDTH), np.float32)
    cv2.circle(ideal, (560, 60), 3, 255.0, -1)
    image = distort_image(ideal, K, DIST)
    assert image.shape == ideal.shape and image.dtype == np.float32
    v, u = np.nonzero(image > 0)
    weights = image[v, u]
    centroid = np.array([np.average(u, weights=weights), np.average(v, weights=weights)])
    expected = distort_points(np.array([560.0, 60.0]), K, DIST)
    np.testing.assert_allclose(centroid, expected, atol=0.1)
    wider = distortion_maps(K, None, (WIDTH, HEIGHT), source_size=(644, 484))
    with pytest.raises(CalibrationError, match="must be 644x484"):
        apply_distortion_maps(ideal, wider)


def test_detected_corners_of_a_distorted_render_undistort_onto_the_ideal_projections():
    """The brief's check: distort_image of an ideal render, detected, undistorted with the
    true coefficients, lands on the pinhole projections to a fraction of a pixel."""
    renderer = BoardRenderer(CalibrationBoard(), K, DIST, (WIDTH, HEIGHT), blur_px=0.8)
    rng = np.random.default_rng(3)
    errors = []
    for rotvec, translation in [
        ((0.2, -0.3, 0.1), (-0.12, -0.09, 0.33)),  # Towards the top-left corner.
        ((-0.35, 0.25, -0.2), (-0.09, -0.06, 0.3)),
        ((0.1, 0.45, 0.3), (-0.16, -0.1, 0.36)),
    ]:
        camera_T_board = pose(np.array(rotvec), translation)
        detection = detect_board(renderer.render(camera_T_board, 1.0, rng), renderer.board)
        assert len(detection) >= 40
        ideal = renderer.project(camera_T_board, distorted=False)[detection.ids]
        undistorted = undistort_points(detection.image_points, K, DIST)
        errors.append(np.linalg.norm(undistorted - ideal, axis=1))
        # Without the model, the corners are pixels away from the pinhole's.
        assert np.linalg.norm(detection.image_points - ideal, axis=1).max() > 5.0
    errors = np.concatenate(errors)
    # Measured: RMS 0.067 px, 99th percentile 0.14 px, worst 0.48 px over 235 corners.
    assert np.sqrt(np.mean(errors**2)) < 0.1
    assert np.percentile(errors, 99) < 0.3
    assert errors.max() < 1.0
