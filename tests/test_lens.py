"""The real camera's model (qp_servo.lens): OpenCV's distortion, the map to the law's
pinhole, its Jacobian, the files, and the refusals."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from qp_servo.calibration import CalibrationError, save_intrinsics
from qp_servo.camera import CameraIntrinsics
from qp_servo.lens import DENSE_POINTS, Lens

DIST = (-0.25, 0.08, 0.001, -0.0005, 0.0)
LENS = Lens(640, 480, 415.7, 414.1, 321.3, 238.6, DIST)


def _pixels(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform([0.0, 0.0], [640.0, 480.0], (n, 2))


def _opencv_normalized(lens: Lens, points: np.ndarray) -> np.ndarray:
    """The reference: cv2.undistortPoints in OpenCV's pixel convention, to 1e-14."""
    ideal = cv2.undistortPoints(
        (points - 0.5).reshape(-1, 1, 2),
        lens.K_opencv,
        np.array(lens.distortion),
        criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-15),
    )
    return ideal.reshape(-1, 2)


@pytest.mark.parametrize("count", [5, DENSE_POINTS + 1, 5000])
def test_normalized_is_opencvs_undistortion(count):
    """Both paths (OpenCV for a few points, Newton for many) agree with OpenCV run to
    convergence, to 1e-8 px (OpenCV stops there), over the whole image."""
    points = _pixels(count)
    gap = np.abs(LENS.normalized(points) - _opencv_normalized(LENS, points)) * LENS.fx
    assert gap.max() < 2e-8


def test_to_pinhole_and_back_is_the_identity():
    points = _pixels(3000, seed=1)
    np.testing.assert_allclose(LENS.from_pinhole(LENS.to_pinhole(points)), points, atol=1e-8)
    few = points[:4]
    np.testing.assert_allclose(LENS.from_pinhole(LENS.to_pinhole(few)), few, atol=1e-8)


def test_from_pinhole_is_opencvs_projection():
    """A ray (X, Y, Z) seen by the pinhole at (f X/Z + cx, f Y/Z + cy) is seen by the
    real camera where cv2.projectPoints puts it (OpenCV's convention + 0.5)."""
    rays = np.column_stack([np.random.default_rng(2).uniform(-0.6, 0.6, (50, 2)), np.ones(50)])
    pinhole = LENS.pinhole
    ideal = pinhole.f * rays[:, :2] + [pinhole.cx, pinhole.cy]
    projected, _ = cv2.projectPoints(
        rays.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), LENS.K_opencv, np.array(DIST)
    )
    np.testing.assert_allclose(
        LENS.from_pinhole(ideal), projected.reshape(-1, 2) + 0.5, rtol=0, atol=1e-9
    )


def test_pinhole_is_the_geometric_mean_focal_length_at_the_same_principal_point():
    pinhole = LENS.pinhole
    assert pinhole.f == pytest.approx(np.sqrt(415.7 * 414.1), rel=1e-15)
    assert (pinhole.cx, pinhole.cy, pinhole.width, pinhole.height) == (321.3, 238.6, 640, 480)
    # Without distortion and with fx = fy the map is the identity (to rounding).
    ideal = Lens.from_intrinsics(CameraIntrinsics.from_fovy(640, 480, 60.0))
    assert not ideal.distorted
    points = _pixels(100)
    np.testing.assert_allclose(ideal.to_pinhole(points), points, rtol=0, atol=1e-12)


def test_fx_not_fy_is_absorbed():
    """With fx != fy and no distortion, the pinhole pixel of a ray is f X/Z + cx."""
    lens = Lens(640, 480, 420.0, 400.0, 320.0, 240.0)
    ray = np.array([0.3, -0.2])
    seen = np.array([420.0 * ray[0] + 320.0, 400.0 * ray[1] + 240.0])
    f = np.sqrt(420.0 * 400.0)
    np.testing.assert_allclose(lens.to_pinhole(seen), f * ray + [320.0, 240.0], atol=1e-12)


def test_distortion_jacobian_is_the_finite_difference_of_the_distortion():
    xy = np.random.default_rng(3).uniform(-0.8, 0.8, (20, 2))
    lens = Lens(640, 480, 400.0, 400.0, 320.0, 240.0, (-0.2, 0.05, 0.002, -0.001, 0.01))
    h = 1e-6
    numeric = np.stack(
        [
            (lens._distort(xy + [h, 0.0]) - lens._distort(xy - [h, 0.0])) / (2 * h),
            (lens._distort(xy + [0.0, h]) - lens._distort(xy - [0.0, h])) / (2 * h),
        ],
        axis=-1,
    )
    np.testing.assert_allclose(lens.distortion_jacobian(xy), numeric, atol=1e-8)


def test_pinhole_area_scale_is_the_map_s_jacobian_determinant():
    point = np.array([[80.0, 400.0]])
    h = 1e-4
    du = (LENS.to_pinhole(point + [h, 0.0]) - LENS.to_pinhole(point - [h, 0.0])) / (2 * h)
    dv = (LENS.to_pinhole(point + [0.0, h]) - LENS.to_pinhole(point - [0.0, h])) / (2 * h)
    det = abs(np.linalg.det(np.column_stack([du[0], dv[0]])))
    assert LENS.pinhole_area_scale(LENS.normalized(point))[0] == pytest.approx(det, rel=1e-6)


def test_files_round_trip_in_both_formats(tmp_path):
    for name in ("camera.json", "camera.yaml"):
        LENS.save(tmp_path / name, rms_px=0.1)
        loaded = Lens.load(tmp_path / name)
        assert loaded.size == LENS.size
        for key in ("fx", "fy", "cx", "cy"):
            assert getattr(loaded, key) == pytest.approx(getattr(LENS, key), abs=1e-9)
        np.testing.assert_allclose(loaded.distortion, LENS.distortion, atol=1e-12)


def test_the_json_file_is_in_qp_servos_convention(tmp_path):
    """save_intrinsics takes OpenCV's K; the file (and the lens) say cx + 0.5."""
    K = np.array([[400.0, 0.0, 319.5], [0.0, 400.0, 239.5], [0.0, 0.0, 1.0]])
    save_intrinsics(tmp_path / "k.json", K, None, (640, 480))
    lens = Lens.load(tmp_path / "k.json")
    assert (lens.cx, lens.cy) == (320.0, 240.0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"width": 0}, "width must be a positive"),
        ({"fx": -1.0}, "focal lengths must be positive"),
        ({"cy": float("nan")}, "cy must be finite"),
        ({"distortion": (0.1, 0.2, 0.3)}, "4 or 5 coefficients"),
    ],
)
def test_refuses_malformed_values(kwargs, message):
    values = {"width": 640, "height": 480, "fx": 400.0, "fy": 400.0, "cx": 320.0, "cy": 240.0}
    with pytest.raises(CalibrationError, match=message):
        Lens(**(values | kwargs))


def test_refuses_a_folding_lens_and_another_image_size():
    LENS.check_invertible()
    with pytest.raises(CalibrationError, match="folds the 640x480 image"):
        Lens(640, 480, 415.7, 415.7, 320.0, 240.0, (0.0, -0.6, 0.0, 0.0, 0.0)).check_invertible()
    with pytest.raises(CalibrationError, match="for 640x480 images, the camera's images are 800"):
        LENS.check_size(800, 600)
