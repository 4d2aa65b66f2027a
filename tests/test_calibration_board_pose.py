"""The board's pose from one detection: accurate through the distorted lens, refused
when the corners cannot fix it."""

import dataclasses

import numpy as np
import pytest

from qp_servo.calibration import (
    BoardRenderer,
    CalibrationBoard,
    CalibrationError,
    detect_board,
    estimate_board_pose,
)
from qp_servo.calibration.transforms import difference, pose

K = np.array([[620.0, 0.0, 322.3], [0.0, 615.0, 238.7], [0.0, 0.0, 1.0]])
DIST = np.array([-0.25, 0.08, 0.001, -0.0005, 0.0])


@pytest.fixture(scope="module")
def view():
    renderer = BoardRenderer(CalibrationBoard(), K, DIST, (640, 480), blur_px=0.8)
    camera_T_board = pose(np.array([0.3, -0.25, 0.2]), [-0.11, -0.08, 0.38])
    image = renderer.render(camera_T_board, 1.0, np.random.default_rng(5))
    return camera_T_board, detect_board(image, renderer.board)


def test_pose_through_the_distorted_lens_is_within_a_few_tenths_of_a_millimetre(view):
    truth, detection = view
    estimate = estimate_board_pose(detection, K, DIST)
    translation_mm, rotation_deg = difference(truth, estimate.camera_T_board)
    # Measured: 0.10 mm, 0.022 deg, 0.074 px RMS.
    assert translation_mm < 0.3 and rotation_deg < 0.05
    assert estimate.rms_px < 0.1 and estimate.errors_px.shape == (len(detection),)
    # Ignoring the lens is millimetres off: the model matters.
    pinhole = estimate_board_pose(detection, K, None)
    assert (
        difference(truth, pinhole.camera_T_board)[0] > 2.0 and pinhole.rms_px > 5 * estimate.rms_px
    )


def test_refuses_too_few_or_collinear_corners(view):
    _, d = view
    few = dataclasses.replace(
        d, ids=d.ids[:5], image_points=d.image_points[:5], object_points=d.object_points[:5]
    )
    with pytest.raises(CalibrationError, match="at least 6 corners, got 5"):
        estimate_board_pose(few, K, DIST)
    rows = d.ids // 11
    row = rows == np.bincount(rows).argmax()
    line = dataclasses.replace(
        d, ids=d.ids[row], image_points=d.image_points[row], object_points=d.object_points[row]
    )
    with pytest.raises(CalibrationError, match="one line"):
        estimate_board_pose(line, K, DIST)
