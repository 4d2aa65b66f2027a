"""The ChArUco board: its frame, texture and corners agree with OpenCV's, and detection
finds them where the texture puts them."""

import cv2
import numpy as np
import pytest

from qp_servo.calibration import (
    PIXEL_CENTRE_OFFSET,
    CalibrationBoard,
    CalibrationError,
    board_image,
    detect_board,
    to_opencv_camera_matrix,
    to_opencv_pixels,
    to_opencv_principal_point,
    to_qp_servo_camera_matrix,
    to_qp_servo_pixels,
    to_qp_servo_principal_point,
)
from qp_servo.calibration.board import dictionary_constant


def test_corner_points_are_opencvs_chessboard_corners_in_double_precision():
    board = CalibrationBoard()
    ours = board.corner_points()
    assert ours.shape == (board.corner_count, 3) == (88, 3)
    np.testing.assert_allclose(ours, board.opencv.getChessboardCorners(), atol=1e-7)
    # Row-major from the top-left inner corner: id 1 is one square along x.
    np.testing.assert_allclose(ours[1] - ours[0], [board.square_length_m, 0, 0])
    np.testing.assert_allclose(ours[board.squares_x - 1] - ours[0], [0, board.square_length_m, 0])


def test_detected_object_points_match_opencvs_match_image_points():
    board = CalibrationBoard(7, 5, 0.03, 0.022)
    texture = board_image(board, pixels_per_square=60)
    detection = detect_board(texture.image, board)
    objects, images = board.opencv.matchImagePoints(
        detection.image_points.astype(np.float32), detection.ids
    )
    np.testing.assert_allclose(detection.object_points, objects.reshape(-1, 3), atol=1e-7)
    np.testing.assert_allclose(detection.image_points, images.reshape(-1, 2), atol=1e-4)


@pytest.mark.parametrize("pixels_per_square", [40, 100])
def test_texture_puts_the_board_frame_where_texel_from_board_says(pixels_per_square):
    board = CalibrationBoard()
    texture = board_image(board, pixels_per_square)
    height, width = texture.image.shape
    margin = texture.margin_px
    assert margin == pixels_per_square // 2
    assert (width, height) == (
        12 * pixels_per_square + 2 * margin,
        9 * pixels_per_square + 2 * margin,
    )
    assert texture.image[0, 0] == 255  # White margin.
    assert texture.size_m == pytest.approx(
        (width / texture.texels_per_m, height / texture.texels_per_m)
    )
    detection = detect_board(texture.image, board)
    assert len(detection) == board.corner_count
    planar = np.column_stack([detection.object_points[:, :2], np.ones(len(detection))])
    expected = (texture.texel_from_board() @ planar.T).T[:, :2]
    # The detector's own accuracy on a sharp, unblurred image.
    assert np.abs(detection.image_points - expected).max() < 0.05


def test_the_top_left_square_of_the_texture_is_where_the_frame_origin_is():
    board = CalibrationBoard()
    texture = board_image(board, 50)
    m = texture.margin_px
    # OpenCV's boards start with a black square at the top-left (odd rows: either
    # pattern); its right and lower neighbours are white squares holding markers (their
    # white rim is 2.5 mm = 6 texels wide).
    assert texture.image[m + 25, m + 25] == 0
    assert texture.image[m + 3, m + 53] == 255
    assert texture.image[m + 53, m + 3] == 255


def test_board_validates_its_description():
    with pytest.raises(CalibrationError, match="at least 3 x 3"):
        CalibrationBoard(2, 5)
    with pytest.raises(CalibrationError, match="marker_length_m"):
        CalibrationBoard(marker_length_m=0.02)
    with pytest.raises(CalibrationError, match="unknown ArUco dictionary 'DICT_5X5_7'"):
        CalibrationBoard(dictionary="DICT_5X5_7")
    with pytest.raises(CalibrationError, match="needs 54 markers; DICT_4X4_50 has 50"):
        CalibrationBoard(dictionary="DICT_4X4_50")
    assert dictionary_constant("5x5_100") == cv2.aruco.DICT_5X5_100
    with pytest.raises(CalibrationError, match="at least 20"):
        board_image(CalibrationBoard(), 10)


def test_detect_board_returns_none_without_a_board_and_refuses_bad_images():
    assert detect_board(np.full((480, 640), 128, np.uint8)) is None
    other = CalibrationBoard(dictionary="DICT_6X6_100")
    assert detect_board(board_image(CalibrationBoard(), 60).image, other) is None
    with pytest.raises(CalibrationError, match="uint8"):
        detect_board(np.zeros((48, 64), np.float32))
    with pytest.raises(CalibrationError, match=r"\(H, W\)"):
        detect_board(np.zeros((48, 64, 2), np.uint8))
    rgb = cv2.cvtColor(board_image(CalibrationBoard(), 60).image, cv2.COLOR_GRAY2RGB)
    assert len(detect_board(rgb)) == 88


def test_pixel_conventions_differ_by_half_a_pixel_both_ways():
    assert PIXEL_CENTRE_OFFSET == 0.5
    assert to_qp_servo_principal_point(319.5, 239.5) == (320.0, 240.0)
    assert to_opencv_principal_point(320.0, 240.0) == (319.5, 239.5)
    points = np.array([[0.0, 0.0], [639.0, 479.0]])
    np.testing.assert_array_equal(to_qp_servo_pixels(points), [[0.5, 0.5], [639.5, 479.5]])
    np.testing.assert_array_equal(to_opencv_pixels(to_qp_servo_pixels(points)), points)
    K = np.array([[600.0, 0, 319.5], [0, 600.0, 239.5], [0, 0, 1]])
    K_qp = to_qp_servo_camera_matrix(K)
    assert (K_qp[0, 2], K_qp[1, 2], K_qp[0, 0]) == (320.0, 240.0, 600.0)
    np.testing.assert_array_equal(to_opencv_camera_matrix(K_qp), K)
