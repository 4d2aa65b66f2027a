"""Marker descriptors: the pose estimate against the true pose, every interaction
matrix against a finite difference of its features under a camera twist, the desired
pose, the angle-axis near 0 and pi, and the errors of bad settings. Numbers only: the
detections are exact projections of the marker's corners, no rendering."""

import re

import numpy as np
import pytest

from qp_servo.camera import CameraIntrinsics
from qp_servo.exceptions import GeometryError, InvalidDescriptor
from qp_servo.targets.marker.descriptors import (
    DEPTH_FROM_CHOICES,
    MARKER_DESCRIPTOR_NAMES,
    Marker25DDescriptor,
    MarkerCameraPoseDescriptor,
    MarkerPointsDescriptor,
    MarkerPoseDescriptor,
    make_marker_descriptor,
)
from qp_servo.targets.marker.detection import MarkerDetection
from qp_servo.targets.marker.geometry import marker_corners
from qp_servo.targets.marker.lines import MarkerLinesDescriptor
from qp_servo.targets.marker.pose import (
    diagonal_intersection,
    estimate_marker_pose,
    rotation_exp,
    rotation_log,
    theta_u_interaction,
)
from qp_servo.targets.points import point_interaction_matrix, skew

K = CameraIntrinsics.from_fovy(640, 480, 60.0)
SIZE = 0.1
Z_STAR = 0.8
SEEDS = range(6)
#: Central-difference step (m, rad): the features go through solvePnP and the angle-axis,
#: whose round-off (~1e-15 relative) the step divides.
H = 1e-6


def se3_exp(xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """exp([xi]) for a twist (v, w): the rotation and translation it moves by."""
    v, w = xi[:3], xi[3:]
    theta = np.linalg.norm(w)
    wx = skew(w)
    if theta < 1e-9:
        jac = np.eye(3) + 0.5 * wx
    else:
        jac = (
            np.eye(3)
            + (1 - np.cos(theta)) / theta**2 * wx
            + (theta - np.sin(theta)) / theta**3 * wx @ wx
        )
    return rotation_exp(w), jac @ v


def moved(rotation, translation, xi):
    """The marker's pose in the camera frame after the camera moves by exp([xi]) in its
    own frame: the old pose composed with the inverse motion."""
    r_m, t_m = se3_exp(xi)
    return r_m.T @ rotation, r_m.T @ (translation - t_m)


def detection(rotation, translation, partial=False) -> MarkerDetection:
    corners = K.project(marker_corners(SIZE) @ rotation.T + translation)
    return MarkerDetection(marker_id=7, corners=corners, partial=partial)


def random_pose(seed: int, max_tilt_deg: float = 40.0):
    """The marker at a random pose in front of the camera: any axis, up to 40 deg."""
    rng = np.random.default_rng(seed)
    axis = rng.normal(size=3)
    angle = np.deg2rad(rng.uniform(5.0, max_tilt_deg))
    rotation = rotation_exp(axis / np.linalg.norm(axis) * angle)
    translation = np.array([*rng.uniform(-0.15, 0.15, 2), rng.uniform(0.5, 1.2)])
    return rotation, translation


def finite_difference(func, rotation, translation, h=H):
    cols = []
    for i in range(6):
        xi = np.zeros(6)
        xi[i] = h
        plus, minus = (
            func(*moved(rotation, translation, xi)),
            func(*moved(rotation, translation, -xi)),
        )
        cols.append((plus - minus) / (2 * h))
    return np.stack(cols, axis=1)


def descriptors():
    return [
        MarkerPointsDescriptor(SIZE, Z_STAR, depth_from="pose"),
        MarkerPoseDescriptor(SIZE, Z_STAR),
        MarkerCameraPoseDescriptor(SIZE, Z_STAR),
        Marker25DDescriptor(SIZE, Z_STAR),
        MarkerLinesDescriptor(SIZE, Z_STAR),
    ]


def test_opencv_object_points_are_ippe_square_order():
    """IPPE_SQUARE's documented points (-a, a), (a, a), (a, -a), (-a, -a), y up, z out,
    are ours (top-left, top-right, bottom-right, bottom-left) with y and z negated."""
    a = SIZE / 2
    ippe = np.array([[-a, a, 0], [a, a, 0], [a, -a, 0], [-a, -a, 0]])
    np.testing.assert_array_equal(marker_corners(SIZE) @ np.diag([1.0, -1.0, -1.0]), ippe)


@pytest.mark.parametrize("seed", SEEDS)
def test_pose_estimate_is_the_true_pose(seed):
    rotation, translation = random_pose(seed)
    r_est, t_est = estimate_marker_pose(detection(rotation, translation).corners, SIZE, K)
    np.testing.assert_allclose(t_est, translation, rtol=0, atol=1e-9)
    assert np.linalg.norm(rotation_log(r_est.T @ rotation)) < 1e-9


@pytest.mark.parametrize("seed", SEEDS)
def test_pose_estimate_with_noisy_corners_is_the_least_squares_pose(seed):
    """The Gauss-Newton converges: the reprojection residual is orthogonal to the pose's
    tangent space (gradient ~ 0) and no worse than IPPE's own."""
    rotation, translation = random_pose(500 + seed)
    rng = np.random.default_rng(seed)
    corners = detection(rotation, translation).corners + rng.normal(0.0, 0.5, (4, 2))
    r_est, t_est = estimate_marker_pose(corners, SIZE, K)

    def residual(r, t):
        return (K.project(marker_corners(SIZE) @ r.T + t) - corners).ravel()

    def cost(xi):
        return np.sum(residual(*moved(r_est, t_est, xi)) ** 2)

    base = residual(r_est, t_est)
    h = 1e-6
    gradient = [(cost(h * e) - cost(-h * e)) / (2 * h) for e in np.eye(6)]
    assert np.abs(gradient).max() < 1e-3
    assert np.linalg.norm(base) < 2.0 * 0.5 * np.sqrt(8)


def test_pose_estimate_next_to_the_desired_pose():
    """Where IPPE_SQUARE returns NaN (a servo's last steps): these corners, 4e-5 px off
    the desired image, came from a converging servo; and random poses within 1e-7."""
    offsets = np.array(
        [
            [3.921382420912778e-05, 1.209939739510446e-06],
            [3.115406360620909e-05, 5.438691829340314e-06],
            [2.706251729023279e-05, -2.779353565074416e-06],
            [3.514335719501105e-05, -6.712614776915871e-06],
        ]
    )
    centre = np.array([0.0, 0.0, Z_STAR])
    r_est, t_est = estimate_marker_pose(detection(np.eye(3), centre).corners + offsets, SIZE, K)
    np.testing.assert_allclose(t_est, centre, atol=1e-6)
    np.testing.assert_allclose(r_est, np.eye(3), atol=1e-6)
    rng = np.random.default_rng(1)
    for _ in range(100):
        rotation = rotation_exp(rng.normal(size=3) * 1e-8)
        translation = centre + np.array([*rng.normal(size=2) * 1e-8, 0.0])
        r_est, t_est = estimate_marker_pose(detection(rotation, translation).corners, SIZE, K)
        np.testing.assert_allclose(t_est, translation, atol=1e-12)
        assert np.linalg.norm(rotation_log(r_est.T @ rotation)) < 1e-10


@pytest.mark.parametrize("roll_deg", [0.0, 90.0, 180.0, -135.0])
def test_pose_estimate_keeps_the_corner_order(roll_deg):
    """Rolled about the optical axis (the corner order is all that tells the rolls
    apart) and at the desired pose itself."""
    rotation = rotation_exp(np.array([0.0, 0.0, np.deg2rad(roll_deg)]))
    translation = np.array([0.0, 0.0, Z_STAR])
    r_est, t_est = estimate_marker_pose(detection(rotation, translation).corners, SIZE, K)
    np.testing.assert_allclose(t_est, translation, atol=1e-9)
    np.testing.assert_allclose(r_est, rotation, atol=1e-9)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("index", range(5), ids=["points", "pose", "pose-camera", "2.5d", "lines"])
def test_interaction_matrix_is_the_derivative_of_the_features(seed, index):
    """Exact for all five (points with per-corner depths from the pose, lines with the
    marker plane from it)."""
    desc = descriptors()[index]
    rotation, translation = random_pose(100 + seed)
    s, depth = desc.measure(detection(rotation, translation), K)
    np.testing.assert_allclose(depth, translation[2], atol=1e-9)
    analytic = desc.interaction_matrix(s, depth, K)

    def features(r, t):
        return desc.measure(detection(r, t), K)[0]

    numeric = finite_difference(features, rotation, translation)
    np.testing.assert_allclose(analytic, numeric, rtol=1e-6, atol=1e-6 * np.abs(analytic).max())


@pytest.mark.parametrize("seed", SEEDS)
def test_points_depth_choices(seed):
    """desired: L_p(s, Z*); mean: half the exact matrix plus half L*; at s* all give L*."""
    rotation, translation = random_pose(200 + seed)
    det = detection(rotation, translation)
    exact_desc, desired_desc, mean_desc = (
        MarkerPointsDescriptor(SIZE, Z_STAR, depth_from=d) for d in DEPTH_FROM_CHOICES
    )
    s, depth = exact_desc.measure(det, K)
    exact = exact_desc.interaction_matrix(s, depth, K)
    depths = (marker_corners(SIZE) @ rotation.T + translation)[:, 2]
    np.testing.assert_allclose(exact, point_interaction_matrix(s.reshape(4, 2), depths, K))
    l_star = point_interaction_matrix(exact_desc.desired(K).reshape(4, 2), Z_STAR, K)
    np.testing.assert_allclose(
        desired_desc.interaction_matrix(s, depth, K),
        point_interaction_matrix(s.reshape(4, 2), Z_STAR, K),
    )
    np.testing.assert_allclose(mean_desc.interaction_matrix(s, depth, K), 0.5 * (exact + l_star))
    for desc in (exact_desc, desired_desc, mean_desc):
        np.testing.assert_allclose(
            desc.interaction_matrix(desc.desired(K), Z_STAR, K), l_star, atol=1e-9
        )


@pytest.mark.parametrize("name", MARKER_DESCRIPTOR_NAMES)
def test_desired_pose_gives_s_star_and_zero_error(name):
    desc = make_marker_descriptor(name, SIZE, Z_STAR)
    det = detection(np.eye(3), np.array([0.0, 0.0, Z_STAR]))
    s, depth = desc.measure(det, K)
    s_star = desc.desired(K)
    assert s.shape == s_star.shape == (desc.size,) == (len(desc.feature_names),)
    np.testing.assert_allclose(s, s_star, atol=1e-9)
    np.testing.assert_allclose(depth, Z_STAR, atol=1e-12)
    np.testing.assert_allclose(desc.pixel_error(det, K), np.zeros(8), atol=1e-9)
    np.testing.assert_allclose(desc.image_points(s_star, K), det.corners, atol=1e-9)
    assert np.all(np.isfinite(desc.interaction_matrix(s_star, Z_STAR, K)))


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("name", MARKER_DESCRIPTOR_NAMES)
def test_image_points_are_the_corners_and_pixel_error_theirs(seed, name):
    desc = make_marker_descriptor(name, SIZE, Z_STAR)
    det = detection(*random_pose(300 + seed))
    s, _ = desc.measure(det, K)
    np.testing.assert_allclose(desc.image_points(s, K), det.corners, atol=1e-8)
    np.testing.assert_allclose(
        desc.pixel_error(det, K), (det.corners - desc.desired_corners(K)).ravel()
    )
    points, depths, borders = desc.visibility_points(det, 0.9)
    np.testing.assert_array_equal(points, det.corners)
    np.testing.assert_array_equal(depths, np.full(4, 0.9))
    assert borders is None


@pytest.mark.parametrize("seed", SEEDS)
def test_diagonal_intersection_is_the_image_of_the_centre(seed):
    rotation, translation = random_pose(400 + seed)
    det = detection(rotation, translation)
    np.testing.assert_allclose(
        diagonal_intersection(det.corners), K.project(translation), atol=1e-9
    )


def test_diagonal_intersection_is_np_cross_bit_for_bit_and_refuses_parallel_diagonals():
    """The written-out cross products give np.cross's result to the last bit (seeded
    quadrilaterals), and diagonals on one line have no intersection."""
    rng = np.random.default_rng(5)
    for _ in range(500):
        quad = rng.uniform(0.0, 640.0, (4, 2))
        p = np.column_stack([quad, np.ones(4)])
        centre = np.cross(np.cross(p[0], p[2]), np.cross(p[1], p[3]))
        np.testing.assert_array_equal(diagonal_intersection(quad), centre[:2] / centre[2])
    on_a_line = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]])
    with pytest.raises(GeometryError, match="do not intersect"):
        diagonal_intersection(on_a_line)


@pytest.mark.parametrize(
    "theta", [0.0, 1e-14, 1e-9, 1e-5, 1e-2, 0.5, np.pi - 1e-3, np.pi - 1e-7, np.pi - 1e-12]
)
def test_theta_u_round_trips_near_zero_and_pi(theta):
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    theta_u = theta * axis
    np.testing.assert_allclose(rotation_log(rotation_exp(theta_u)), theta_u, rtol=1e-9, atol=1e-15)
    assert np.all(np.isfinite(theta_u_interaction(theta_u)))


def test_theta_u_at_pi_is_a_half_turn_about_the_axis():
    for axis in np.eye(3):
        rotation = np.diag(2 * axis - 1.0)  # +1 on the axis, -1 elsewhere.
        theta_u = rotation_log(rotation)
        np.testing.assert_allclose(np.abs(theta_u), np.pi * axis, atol=1e-15)
        np.testing.assert_allclose(rotation_exp(theta_u), rotation, atol=1e-15)
        lmat = theta_u_interaction(theta_u)
        assert np.all(np.isfinite(lmat))


@pytest.mark.parametrize("theta", [1e-7, 5e-3, 1e-2, 0.7, 2.0, np.pi - 1e-3])
def test_theta_u_interaction_is_the_derivative_of_theta_u(theta):
    """Including both sides of the series switch at 1e-2, and near pi."""
    axis = np.array([-0.2, 0.9, 0.4]) / np.linalg.norm([-0.2, 0.9, 0.4])
    rotation = rotation_exp(theta * axis)
    h = 1e-7
    numeric = np.stack(
        [
            (
                rotation_log(rotation @ rotation_exp(h * e))
                - rotation_log(rotation @ rotation_exp(-h * e))
            )
            / (2 * h)
            for e in np.eye(3)
        ],
        axis=1,
    )
    np.testing.assert_allclose(theta_u_interaction(theta * axis), numeric, atol=1e-7)


def test_pose_features_of_a_marker_upside_down():
    """A half turn about the optical axis (Chaumette 1998's case): theta u = +-pi z."""
    desc = MarkerPoseDescriptor(SIZE, Z_STAR)
    det = detection(np.diag([-1.0, -1.0, 1.0]), np.array([0.0, 0.0, Z_STAR]))
    s, _ = desc.measure(det, K)
    np.testing.assert_allclose(np.abs(s[3:]), [0.0, 0.0, np.pi], atol=1e-9)
    assert np.all(np.isfinite(desc.interaction_matrix(s, Z_STAR, K)))


@pytest.mark.parametrize("name", MARKER_DESCRIPTOR_NAMES)
def test_partial_detection_is_not_measured(name):
    desc = make_marker_descriptor(name, SIZE)
    det = detection(np.eye(3), np.array([0.0, 0.0, Z_STAR]), partial=True)
    assert desc.measure(det, K) is None
    assert desc.features(det, K).shape == (desc.size,)


def test_pixel_scale_per_coordinate():
    points = MarkerPointsDescriptor(SIZE, Z_STAR)
    np.testing.assert_array_equal(points.pixel_scale(K), np.ones(8))
    pose = MarkerPoseDescriptor(SIZE, Z_STAR).pixel_scale(K)
    a = SIZE / 2
    np.testing.assert_allclose(pose[:2], K.f / Z_STAR)  # Every corner moves f/Z* px per m.
    np.testing.assert_allclose(pose[2], K.f * a * np.sqrt(2) / Z_STAR**2)
    np.testing.assert_allclose(pose[5], K.f * a * np.sqrt(2) / Z_STAR)  # Roll: the radius.
    assert 0 < pose[3] < 0.1 * pose[5]  # Tilts barely move the corners.
    twofive = Marker25DDescriptor(SIZE, Z_STAR).pixel_scale(K)
    np.testing.assert_allclose(twofive[:2], 1.0, rtol=1e-2)
    assert np.all(np.isfinite(twofive)) and np.all(twofive > 0)


@pytest.mark.parametrize(
    ("args", "options", "match"),
    [
        (
            ("ponts", SIZE),
            {},
            "choose from: points, pose, pose-camera, 2.5d, lines); did you mean 'points'",
        ),
        (("pose", 0.0), {}, "marker size must be positive"),
        (("pose", -0.1), {}, "marker size must be positive"),
        (("pose", float("nan")), {}, "marker size must be positive"),
        (("2.5d", SIZE, 0.0), {}, "desired depth must be positive"),
        (("points", SIZE), {"depth_from": "mea"}, "pose, desired, mean"),
        (("pose", SIZE), {"depth_from": "pose"}, "options: none"),
    ],
)
def test_bad_settings_raise_one_line(args, options, match):
    with pytest.raises(InvalidDescriptor, match=re.escape(match)) as info:
        make_marker_descriptor(*args, **options)
    assert "\n" not in str(info.value)


def test_factory_builds_each_class_with_its_name():
    for name, cls in zip(
        MARKER_DESCRIPTOR_NAMES,
        (
            MarkerPointsDescriptor,
            MarkerPoseDescriptor,
            MarkerCameraPoseDescriptor,
            Marker25DDescriptor,
            MarkerLinesDescriptor,
        ),
        strict=True,
    ):
        desc = make_marker_descriptor(name, SIZE, 0.6)
        assert type(desc) is cls and desc.name == name and desc.desired_depth == 0.6
    assert make_marker_descriptor("points", SIZE, depth_from="mean").depth_from == "mean"


@pytest.mark.parametrize(
    ("name", "options"),
    [("points", {"depth_from": d}) for d in DEPTH_FROM_CHOICES]
    + [("pose", {}), ("2.5d", {}), ("lines", {})],
)
def test_each_descriptor_servos_a_free_camera_to_the_desired_pose(name, options):
    """The signs end to end: xi = -lambda L^+ e, integrated exactly on SE(3) from a
    pose 25 deg and 15 cm off, brings the marker to the desired pose."""
    desc = make_marker_descriptor(name, SIZE, Z_STAR, **options)
    rotation = rotation_exp(np.deg2rad(25.0) * np.array([0.6, -0.48, 0.64]))
    translation = np.array([0.1, -0.08, 1.1])
    s_star, dt, gain = desc.desired(K), 0.05, 2.0
    for _ in range(150):
        s, depth = desc.measure(detection(rotation, translation), K)
        xi = -gain * np.linalg.pinv(desc.interaction_matrix(s, depth, K)) @ (s - s_star)
        rotation, translation = moved(rotation, translation, xi * dt)
    np.testing.assert_allclose(translation, [0.0, 0.0, Z_STAR], atol=1e-5)
    np.testing.assert_allclose(rotation, np.eye(3), atol=1e-5)


def sinc(x: float) -> float:
    """The unnormalised sinc x = sin x / x (1 at 0) of the module docstring's L_theta_u."""
    return 1.0 - x * x / 6.0 if abs(x) < 1e-4 else float(np.sin(x) / x)


@pytest.mark.parametrize("theta", [1e-6, 0.3, 2.0, np.pi - 1e-6])
def test_sinc_is_unnormalised_and_gives_the_cotangent_form(theta):
    """The docstring's sinc form of L_theta_u equals the cotangent form the code uses."""
    assert sinc(theta) == pytest.approx(np.sin(theta) / theta, rel=1e-12)
    assert sinc(0.0) == 1.0
    ratio = sinc(theta) / sinc(theta / 2) ** 2
    assert ratio == pytest.approx((theta / 2) / np.tan(theta / 2), rel=1e-9)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("name", ["pose", "pose-camera", "2.5d"])
def test_goal_in_camera_puts_the_marker_at_its_desired_pose(seed, name):
    """The desired camera c* that the pose features give sees the marker at
    (I, (0, 0, Z*)): cT_m = cT_c* c*T_m with the marker's true pose cT_m."""
    desc = make_marker_descriptor(name, SIZE, Z_STAR)
    rotation, translation = random_pose(500 + seed)
    s, _ = desc.measure(detection(rotation, translation), K)
    goal_rotation, goal_position = desc.goal_in_camera(s, K)
    np.testing.assert_allclose(goal_rotation, rotation, atol=1e-9)
    np.testing.assert_allclose(
        goal_position + goal_rotation @ np.array([0.0, 0.0, Z_STAR]), translation, atol=1e-9
    )
    assert desc.goal_in_camera(s) is None  # The 2.5-D centre is in pixels: K is needed.
    assert MarkerPointsDescriptor(SIZE, Z_STAR).goal_in_camera(s, K) is None
