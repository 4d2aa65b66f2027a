"""Detections mapped from a distorted camera's pixels to the law's pinhole: the sphere
(moments of the undistorted blob) and the marker (its corners), against exact images.

The oracle for the sphere is an exact raster: a pixel of the distorted image is the
sphere's when the ray through its centre, undistorted, falls inside the sphere's exact
pinhole ellipse (qp_servo.targets.sphere.sphere_image). That is the image a lens
would give of a point-sampled render, with no resampling.
"""

from __future__ import annotations

import numpy as np
import pytest

from qp_servo.camera import CameraIntrinsics
from qp_servo.lens import Lens
from qp_servo.targets.base import Detection
from qp_servo.targets.marker.detection import MarkerDetection
from qp_servo.targets.sphere import Ellipse, SphereDetection, detect_sphere, sphere_image
from qp_servo.targets.undistortion import UndistortingDetector

WIDTH, HEIGHT = 640, 480
TRUTH = CameraIntrinsics.from_fovy(WIDTH, HEIGHT, 60.0)
LENS = Lens.from_intrinsics(TRUTH, (-0.25, 0.08, 0.001, -0.0005, 0.0))
RADIUS_M = 0.05


@pytest.fixture(scope="module")
def pixel_rays() -> tuple[np.ndarray, np.ndarray]:
    """Every pixel centre of the real image, and its pinhole pixel."""
    u, v = np.meshgrid(np.arange(WIDTH) + 0.5, np.arange(HEIGHT) + 0.5)
    grid = np.stack([u.ravel(), v.ravel()], axis=1)
    return grid, LENS.to_pinhole(grid)


def _raster(points: np.ndarray, ellipse: Ellipse) -> np.ndarray:
    d = points - ellipse.center
    inside = np.einsum("ni,ij,nj->n", d, ellipse.shape, d) <= 1.0
    image = np.full((HEIGHT * WIDTH, 3), 100, dtype=np.uint8)
    image[inside] = (217, 13, 13)
    return image.reshape(HEIGHT, WIDTH, 3)


def _spheres(count: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    centres = []
    while len(centres) < count:
        z = rng.uniform(0.4, 1.2)
        centre = np.array([rng.uniform(-0.6, 0.6) * z, rng.uniform(-0.45, 0.45) * z, z])
        ellipse = sphere_image(centre, RADIUS_M, LENS.pinhole)
        if 40 < ellipse.center[0] < WIDTH - 40 and 40 < ellipse.center[1] < HEIGHT - 40:
            centres.append(centre)
    return centres


def test_undistorted_sphere_is_the_exact_pinhole_ellipse(pixel_rays):
    """Over the image, the undistorted centre is within 0.2 px and the semi-axes within
    0.2 px of the exact pinhole ellipse, near the ideal camera's own pixelation error
    (the same raster without a lens); the raw blob is off by up to tens of px."""
    grid, ideal = pixel_rays
    undistorted, baseline, raw = [], [], []
    for centre in _spheres(24, seed=0):
        exact = sphere_image(centre, RADIUS_M, LENS.pinhole)
        seen = detect_sphere(_raster(ideal, exact))
        assert seen is not None and not seen.truncated
        mapped = seen.undistorted(LENS)
        ideal_camera = detect_sphere(_raster(grid, exact))
        axes = np.array(exact.semi_axes)
        undistorted.append(
            (
                np.linalg.norm(mapped.ellipse.center - exact.center),
                np.abs(np.array(mapped.ellipse.semi_axes) - axes).max(),
            )
        )
        baseline.append(
            (
                np.linalg.norm(ideal_camera.ellipse.center - exact.center),
                np.abs(np.array(ideal_camera.ellipse.semi_axes) - axes).max(),
            )
        )
        raw.append(np.linalg.norm(seen.ellipse.center - exact.center))
        assert mapped.boundary is None and mapped.ellipse_method == "moments"
        assert mapped.area_px == pytest.approx(exact.area, rel=0.02)
    undistorted, baseline = np.array(undistorted), np.array(baseline)
    assert undistorted[:, 0].max() < 0.2 and undistorted[:, 1].max() < 0.2
    assert np.median(undistorted[:, 0]) < 2.5 * max(np.median(baseline[:, 0]), 0.02)
    assert max(raw) > 10.0


def test_undistorted_truncated_sphere_refits_its_undistorted_boundary(pixel_rays):
    """A sphere cut by the left border (a sixth of it out of view): the ellipse fitted
    to the undistorted boundary is within 0.5 px of the exact one (0.07 px measured),
    where the raw fit is ~50 px off."""
    _, ideal = pixel_rays
    exact = sphere_image(np.array([-0.46, 0.05, 0.55]), RADIUS_M, LENS.pinhole)
    seen = detect_sphere(_raster(ideal, exact))
    assert seen.truncated and seen.ellipse_method == "contour-fit"
    assert seen.visible_fraction < 0.9
    mapped = seen.undistorted(LENS)
    assert mapped.truncated and mapped.ellipse_method == "contour-fit"
    assert np.linalg.norm(mapped.ellipse.center - exact.center) < 0.5
    assert np.linalg.norm(seen.ellipse.center - exact.center) > 20.0


def test_a_detection_without_pixels_is_mapped_through_the_local_jacobian(pixel_rays):
    """Built by hand (no blob), the ellipse goes through the undistortion's Jacobian at
    its centre: first-order exact, within 0.5 px of the pixel-based result here."""
    _, ideal = pixel_rays
    exact = sphere_image(np.array([0.25, -0.15, 0.9]), RADIUS_M, LENS.pinhole)
    seen = detect_sphere(_raster(ideal, exact))
    by_hand = SphereDetection(
        center=seen.center,
        radius=seen.radius,
        area_px=seen.area_px,
        ellipse=seen.ellipse,
        truncated=False,
        bbox=seen.bbox,
        image_size=seen.image_size,
    )
    approximate = by_hand.undistorted(LENS)
    exact_mapping = seen.undistorted(LENS)
    assert np.linalg.norm(approximate.ellipse.center - exact_mapping.ellipse.center) < 0.5
    np.testing.assert_allclose(
        approximate.ellipse.semi_axes, exact_mapping.ellipse.semi_axes, atol=0.5
    )


def test_undistorted_marker_corners_are_the_pinhole_projections():
    corners_pinhole = np.array([[100.0, 80.0], [260.0, 90.0], [250.0, 240.0], [95.0, 230.0]])
    seen = MarkerDetection(7, LENS.from_pinhole(corners_pinhole), partial=True)
    mapped = seen.undistorted(LENS)
    assert isinstance(mapped, Detection)
    assert mapped.marker_id == 7 and mapped.partial
    np.testing.assert_allclose(mapped.corners, corners_pinhole, rtol=0, atol=1e-7)
    assert not mapped.corners.flags.writeable


class _Recorder:
    """A detector that returns one detection and counts resets."""

    def __init__(self, detection):
        self.detection, self.resets = detection, 0

    def __call__(self, image):
        return self.detection

    def reset(self):
        self.resets += 1


def test_undistorting_detector_maps_every_detection_and_checks_the_size():
    corners = np.array([[100.0, 80.0], [260.0, 90.0], [250.0, 240.0], [95.0, 230.0]])
    inner = _Recorder(MarkerDetection(1, LENS.from_pinhole(corners)))
    detector = UndistortingDetector(inner, LENS)
    image = np.zeros((HEIGHT, WIDTH, 3), dtype=np.uint8)
    np.testing.assert_allclose(detector(image).corners, corners, atol=1e-7)
    detector.reset()
    assert inner.resets == 1
    assert UndistortingDetector(_Recorder(None), LENS)(image) is None
    with pytest.raises(Exception, match="for 640x480 images"):
        detector(np.zeros((240, 320, 3), dtype=np.uint8))
