"""The sphere detector against the exact sphere image, on frames rendered from the
tracking scene at the keyframe ``qn`` with the mocap sphere moved around the view.

Measured accuracy (~190 random whole views, depths 0.4-2.0 m, radii 11-54 px): centre
error <= 0.13 px, radius error -0.24..+0.01 px, area -1.9..+0.2 % (MuJoCo draws the
sphere as a 28-slice mesh, so its silhouette is ~0.8 % smaller than the true one),
centre recovered by ``sphere_from_ellipse`` within 1.2 % of the distance. The
tolerances below leave a margin over those numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pytest

from qp_servo.camera import CameraIntrinsics, optical_pose
from qp_servo.exceptions import InvalidImage
from qp_servo.rendering.renderer import EyeRenderer
from qp_servo.scene.files import load_model
from qp_servo.targets.sphere.detection import SphereDetection, detect_sphere, with_pixel_noise
from qp_servo.targets.sphere.geometry import sphere_from_ellipse, sphere_image

RADIUS = 0.05  # Radius of the geom target_sphere, m.
DEPTHS = (0.4, 0.6, 0.9, 1.4, 2.0)  # m.
# Where the sphere goes at each depth, as fractions of the largest offset from the
# principal point that keeps the whole disc inside the image: 5 x 5 = 25 views.
OFFSETS = ((0.0, 0.0), (0.75, 0.7), (-0.75, 0.7), (0.75, -0.7), (-0.75, -0.7))
FLOOR_CLEARANCE = 0.12  # Keep the sphere centre this high above the floor, m.

CENTER_TOL_PX = 0.5
RADIUS_TOL_PX = 0.5
AREA_REL_TOL = 0.025
POSITION_REL_TOL = 0.02  # Of the distance, for sphere_from_ellipse on whole views.


@dataclass
class Scene:
    model: mujoco.MjModel
    data: mujoco.MjData
    renderer: EyeRenderer
    intrinsics: CameraIntrinsics
    rotation: np.ndarray  # World from optical frame.
    position: np.ndarray  # Camera centre in the world, m.
    mocap: int

    def render_at(self, p_optical) -> np.ndarray:
        """Render with the sphere centre at ``p_optical`` (optical frame, m)."""
        self.data.mocap_pos[self.mocap] = self.rotation @ np.asarray(p_optical) + self.position
        mujoco.mj_forward(self.model, self.data)
        return self.renderer.render(self.data)


@pytest.fixture(scope="module")
def scene():
    model = load_model("sphere_tracking")
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("qn").id)
    mujoco.mj_forward(model, data)
    rotation, position = optical_pose(model, data)
    with EyeRenderer(model) as renderer:
        yield Scene(
            model=model,
            data=data,
            renderer=renderer,
            intrinsics=renderer.intrinsics,
            rotation=rotation,
            position=position,
            mocap=int(model.body_mocapid[model.body("target").id]),
        )


def in_view_positions(scene: Scene) -> list[np.ndarray]:
    k = scene.intrinsics
    camera_height = scene.position[2]
    positions = []
    for z in DEPTHS:
        margin = 1.3 * k.f * RADIUS / z + 3.0  # Px; off-axis silhouettes are elongated.
        for fx, fy in OFFSETS:
            xn = fx * (k.cx - margin) / k.f
            yn = fy * (k.cy - margin) / k.f
            yn = min(yn, (camera_height - FLOOR_CLEARANCE) / z)  # Image down = world down.
            positions.append(np.array([xn * z, yn * z, z]))
    return positions


def whole_in_image(ellipse, k: CameraIntrinsics, margin: float = 1.0) -> bool:
    boundary = ellipse.point_at(np.linspace(0.0, 2.0 * np.pi, 360, endpoint=False))
    return bool(np.all(k.contains(boundary, margin=margin)))


def x_with_extreme_at(u_target: float, z: float, k: CameraIntrinsics, angle: float) -> float:
    """Optical x (at depth z, on the horizontal axis) putting the silhouette point at
    image angle ``angle`` (0: rightmost, pi: leftmost) at ``u_target``, by bisection
    on the exact sphere image."""
    lo, hi = 0.0, 2.0 * z
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        u = sphere_image(np.array([mid, 0.0, z]), RADIUS, k).point_at(angle)[0]
        lo, hi = (mid, hi) if u < u_target else (lo, mid)
    return 0.5 * (lo + hi)


def test_whole_views_match_the_exact_sphere_image(scene):
    k = scene.intrinsics
    positions = in_view_positions(scene)
    assert len(positions) >= 20
    for p in positions:
        truth = sphere_image(p, RADIUS, k)
        assert whole_in_image(truth, k), p
        det = detect_sphere(scene.render_at(p))
        assert det is not None, p
        assert not det.truncated, p
        assert det.ellipse_method == "moments"
        assert np.linalg.norm(det.center - truth.center) < CENTER_TOL_PX, p
        assert abs(det.radius - truth.radius) < RADIUS_TOL_PX, p
        assert abs(det.area_px - truth.area) < AREA_REL_TOL * truth.area, p
        # The mask covers the whole disc: shaded limb included, nothing else.
        assert det.visible_fraction == pytest.approx(1.0, abs=0.03)
        np.testing.assert_allclose(det.ellipse.center, det.center)
        np.testing.assert_allclose(det.ellipse.semi_axes, truth.semi_axes, atol=0.5)


def test_sphere_from_detected_ellipse_recovers_the_centre(scene):
    k = scene.intrinsics
    for p in in_view_positions(scene):
        det = detect_sphere(scene.render_at(p))
        estimate = sphere_from_ellipse(det.ellipse, RADIUS, k)
        distance = np.linalg.norm(p)
        assert np.linalg.norm(estimate - p) < POSITION_REL_TOL * distance, p


def test_silhouette_points_follow_the_true_silhouette(scene):
    k = scene.intrinsics
    angles = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)
    for p in in_view_positions(scene)[::4]:
        det = detect_sphere(scene.render_at(p))
        truth = sphere_image(p, RADIUS, k)
        points = det.silhouette_points(angles)
        assert points.shape == (16, 2)
        np.testing.assert_allclose(points, det.ellipse.point_at(angles))
        np.testing.assert_allclose(points, truth.point_at(angles), atol=0.6)
        np.testing.assert_allclose(det.silhouette_points(np.pi / 2), points[4])
        assert det.silhouette_points(np.pi / 2)[1] < det.center[1]  # pi/2 is up.


def test_contour_lies_on_the_silhouette(scene):
    p = np.array([0.05, -0.03, 0.7])
    det = detect_sphere(scene.render_at(p))
    truth = sphere_image(p, RADIUS, scene.intrinsics)
    assert det.contour.ndim == 2 and det.contour.shape[1] == 2
    assert det.contour.dtype == float
    offset = det.contour - truth.center
    level = np.sqrt(np.einsum("ni,ij,nj->n", offset, truth.shape, offset))
    # Pixel-edge midpoints: within half a pixel (plus mesh facets) of the boundary.
    assert np.all(np.abs(level - 1.0) * truth.radius < 1.0)
    # In polygon order about the centroid, and one crack point per boundary edge.
    angles = np.arctan2(*(det.contour - det.center).T[::-1])
    assert np.all(np.diff(angles) >= 0.0)
    assert len(det.contour) == len(det.boundary.crack_points)
    # A noisy copy keeps the pixels' contour (computed from the same blob).
    noisy = det.with_pixel_noise(0.5, np.random.default_rng(0))
    np.testing.assert_array_equal(noisy.contour, det.contour)
    assert not det.contour.flags.writeable


@pytest.mark.parametrize(
    "p",
    [
        (0.0, 0.0, -0.8),  # Behind the camera.
        (0.4, 0.0, 0.0),  # Beside it, in the camera plane.
        (1.2, 0.0, 0.8),  # Far right of the field of view.
        (-1.2, 0.0, 0.8),  # Far left.
        (0.0, -1.0, 0.8),  # Far above.
    ],
)
def test_no_detection_when_the_sphere_is_out_of_view(scene, p):
    assert detect_sphere(scene.render_at(p)) is None


def test_no_detection_just_beyond_the_border(scene):
    k = scene.intrinsics
    z = 1.0
    x = x_with_extreme_at(k.width + 2.0, z, k, np.pi)  # Leftmost point 2 px outside.
    assert detect_sphere(scene.render_at((x, 0.0, z))) is None


def test_truncated_only_when_the_border_cuts_the_disc(scene):
    k = scene.intrinsics
    z = 1.0
    inside = x_with_extreme_at(k.width - 2.0, z, k, 0.0)
    det = detect_sphere(scene.render_at((inside, 0.0, z)))
    assert det is not None and not det.truncated
    cut = x_with_extreme_at(k.width + 2.0, z, k, 0.0)
    det = detect_sphere(scene.render_at((cut, 0.0, z)))
    assert det is not None and det.truncated
    assert det.bbox[0] + det.bbox[2] == k.width


def render_centred_at_pixel(scene: Scene, uv, z: float):
    """Render with the sphere centre projecting to pixel ``uv`` at depth ``z``."""
    k = scene.intrinsics
    p = np.array([(uv[0] - k.cx) / k.f * z, (uv[1] - k.cy) / k.f * z, z])
    return p, sphere_image(p, RADIUS, k), detect_sphere(scene.render_at(p))


@pytest.mark.parametrize("uv", [(0.0, 240.0), (640.0, 240.0), (320.0, 0.0), (320.0, 480.0)])
def test_half_views_are_truncated_and_the_fit_extrapolates(scene, uv):
    """Sphere centre projected on the middle of a border: half of the silhouette is
    visible, and the contour fit recovers the whole ellipse. Measured at 0.8 m
    (radius 26 px): centre <= 1.0 px, semi-axes <= 1.0 px, position <= 1.9 %."""
    k = scene.intrinsics
    p, truth, det = render_centred_at_pixel(scene, uv, 0.8)
    assert det is not None
    assert det.truncated
    assert det.ellipse_method == "contour-fit"
    assert det.area_px / truth.area == pytest.approx(0.47, abs=0.03)
    assert det.visible_fraction == pytest.approx(det.area_px / truth.area, abs=0.05)
    assert np.linalg.norm(det.ellipse.center - truth.center) < 1.5
    np.testing.assert_allclose(det.ellipse.semi_axes, truth.semi_axes, atol=1.5)
    estimate = sphere_from_ellipse(det.ellipse, RADIUS, k)
    assert np.linalg.norm(estimate - p) < 0.03 * np.linalg.norm(p)
    # The contour reaches the border (u = 0/W or v = 0/H) and never leaves the image.
    assert np.all(k.contains(det.contour))
    on_border = ~k.contains(det.contour, margin=1e-9)
    assert on_border.any()


def test_corner_views_give_a_rough_estimate(scene):
    """A quarter of the silhouette visible: the fit is only rough (measured at 0.8 m:
    6.5 px centre error, 13 % position error), but it still extrapolates."""
    p, truth, det = render_centred_at_pixel(scene, (0.0, 0.0), 0.8)
    assert det.truncated and det.ellipse_method == "contour-fit"
    assert det.area_px / truth.area == pytest.approx(0.27, abs=0.03)
    assert np.linalg.norm(det.ellipse.center - truth.center) < 10.0
    assert np.linalg.norm(det.center - truth.center) > 10.0  # The visible centroid.


def test_flipped_view_mirrors_the_detection(scene):
    """A non-contiguous (flipped) view is accepted and v maps to H - v exactly."""
    image = scene.render_at((0.1, 0.05, 0.9))
    det = detect_sphere(image)
    flipped = detect_sphere(image[::-1])
    assert flipped.area_px == det.area_px
    np.testing.assert_allclose(flipped.center, [det.center[0], image.shape[0] - det.center[1]])


@pytest.mark.parametrize(
    "bad",
    [
        [[0, 0, 0]],
        None,
        np.zeros((48, 64), dtype=np.uint8),
        np.zeros((48, 64, 4), dtype=np.uint8),
        np.zeros((48, 64, 3, 1), dtype=np.uint8),
        np.zeros((48, 64, 3), dtype=np.float32),
        np.zeros((48, 64, 3), dtype=np.uint16),
        np.zeros((48, 64, 3), dtype=bool),
        np.zeros((0, 64, 3), dtype=np.uint8),
        np.zeros((48, 0, 3), dtype=np.uint8),
    ],
)
def test_invalid_images_raise_invalid_image(bad):
    with pytest.raises(InvalidImage) as info:
        detect_sphere(bad)
    assert "\n" not in str(info.value)


def test_min_area_rejects_small_blobs():
    image = np.zeros((40, 50, 3), dtype=np.uint8)
    image[10:13, 20:24] = (217, 13, 13)  # 12 pixels.
    assert detect_sphere(image).area_px == 12
    assert detect_sphere(image, min_area_px=13) is None
    with pytest.raises(ValueError):
        detect_sphere(image, min_area_px=0)


def test_largest_blob_wins_and_holes_are_filled():
    image = np.zeros((60, 80, 3), dtype=np.uint8)
    image[5:10, 5:10] = (217, 13, 13)
    image[20:40, 30:50] = (160, 10, 10)
    image[28:32, 38:42] = (255, 255, 255)  # A highlight that is not "red".
    det = detect_sphere(image)
    assert det.area_px == 400
    np.testing.assert_allclose(det.center, [40.0, 30.0])
    assert det.bbox == (30, 20, 20, 20)
    assert not det.truncated


def test_dark_grey_and_black_are_not_red():
    image = np.zeros((30, 30, 3), dtype=np.uint8)
    image[:10] = (110, 112, 117)  # The floor's grey.
    image[10:20] = (25, 2, 2)  # Reddish but nearly black: no reliable hue.
    image[20:] = (200, 120, 120)  # Pink: too unsaturated.
    assert detect_sphere(image) is None


@pytest.fixture(scope="module")
def detection(scene) -> SphereDetection:
    return detect_sphere(scene.render_at((0.12, -0.08, 0.7)))


def test_pixel_noise_zero_sigma_is_identity(detection):
    rng = np.random.default_rng(0)
    assert with_pixel_noise(detection, 0.0, rng) is detection
    assert detection.with_pixel_noise(0, rng) is detection
    assert rng.normal() == np.random.default_rng(0).normal()  # Nothing was drawn.


def test_pixel_noise_is_seeded_and_deterministic(detection):
    a = with_pixel_noise(detection, 0.7, np.random.default_rng(42))
    b = detection.with_pixel_noise(0.7, np.random.default_rng(42))
    c = with_pixel_noise(detection, 0.7, np.random.default_rng(43))
    np.testing.assert_array_equal(a.center, b.center)
    np.testing.assert_array_equal(a.ellipse.shape, b.ellipse.shape)
    assert a.radius == b.radius
    assert not np.array_equal(a.center, c.center)


def test_pixel_noise_moves_the_ellipse_and_keeps_its_axes(detection):
    center, shape = detection.center.copy(), detection.ellipse.shape.copy()
    noisy = with_pixel_noise(detection, 0.7, np.random.default_rng(1))
    delta = noisy.center - detection.center
    assert np.linalg.norm(delta) > 0.0
    np.testing.assert_allclose(noisy.ellipse.center, detection.ellipse.center + delta)
    _, before = np.linalg.eigh(detection.ellipse.shape)
    _, after = np.linalg.eigh(noisy.ellipse.shape)
    np.testing.assert_allclose(np.abs(before.T @ after), np.eye(2), atol=1e-9)
    a, b = noisy.ellipse.semi_axes
    assert noisy.radius == pytest.approx(np.sqrt(a * b))
    assert noisy.area_px == detection.area_px
    assert noisy.truncated == detection.truncated
    np.testing.assert_array_equal(noisy.contour, detection.contour)
    # The original is untouched.
    np.testing.assert_array_equal(detection.center, center)
    np.testing.assert_array_equal(detection.ellipse.shape, shape)


def test_pixel_noise_statistics_and_clamp(detection):
    rng = np.random.default_rng(7)
    draws = np.array([with_pixel_noise(detection, 0.5, rng).center for _ in range(2000)])
    np.testing.assert_allclose(draws.mean(axis=0), detection.center, atol=0.05)
    np.testing.assert_allclose(draws.std(axis=0), 0.5, rtol=0.1)
    for _ in range(50):
        huge = with_pixel_noise(detection, 500.0, rng)
        assert min(huge.ellipse.semi_axes) >= 0.5 - 1e-9
    with pytest.raises(ValueError):
        with_pixel_noise(detection, -1.0, rng)


def test_detection_is_frozen(detection):
    with pytest.raises(AttributeError):
        detection.radius = 3.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        detection.center[0] = 1.0
