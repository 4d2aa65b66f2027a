"""Interaction matrices against finite differences of their features under a camera
twist, and the exact sphere geometry."""

import numpy as np
import pytest
from mink import SE3

from qp_servo.camera import CameraIntrinsics
from qp_servo.exceptions import InvalidDescriptor
from qp_servo.targets.points import point_interaction_matrix
from qp_servo.targets.sphere.descriptors import DESCRIPTOR_NAMES, make_descriptor
from qp_servo.targets.sphere.geometry import sphere_from_ellipse, sphere_image

K = CameraIntrinsics.from_fovy(640, 480, 60.0)
R = 0.05


def moved(points: np.ndarray, twist: np.ndarray, dt: float) -> np.ndarray:
    """Static points seen from the camera after it moves by exp(twist dt) (own frame)."""
    pose = SE3.exp(twist * dt).inverse()
    return points @ pose.rotation().as_matrix().T + pose.translation()


def finite_difference(func, points, eps=1e-6):
    cols = []
    for i in range(6):
        xi = np.zeros(6)
        xi[i] = 1.0
        cols.append((func(moved(points, xi, eps)) - func(moved(points, xi, -eps))) / (2 * eps))
    return np.stack(cols, axis=1)


@pytest.mark.parametrize("seed", range(5))
def test_point_interaction_matrix_is_the_derivative_of_projection(seed):
    rng = np.random.default_rng(seed)
    points = np.column_stack([rng.uniform(-0.4, 0.4, (4, 2)), rng.uniform(0.5, 2.0, 4)])

    def project(p):
        return K.project(p).ravel()

    analytic = point_interaction_matrix(K.project(points), points[:, 2], K)
    numeric = finite_difference(project, points)
    np.testing.assert_allclose(analytic, numeric, rtol=1e-6, atol=1e-6 * np.abs(analytic).max())


@pytest.mark.parametrize("seed", range(5))
def test_sphere_interaction_matrix_is_exact_through_the_image(seed):
    """s = P0/R measured from the exact image ellipse; L_s against its derivative."""
    rng = np.random.default_rng(100 + seed)
    p0 = np.array([*rng.uniform(-0.25, 0.25, 2), rng.uniform(0.4, 2.0)])
    desc = make_descriptor("sphere", R)

    def features(p):
        return desc.features_from_ellipse(sphere_image(p[0], R, K), K)

    s = features(p0[None, :])
    np.testing.assert_allclose(s, p0 / R, rtol=1e-9)
    analytic = desc.interaction_matrix(s, float(p0[2]), K)
    numeric = finite_difference(features, p0[None, :])
    np.testing.assert_allclose(analytic, numeric, rtol=1e-6, atol=1e-6 * np.abs(analytic).max())


def test_sphere_matrix_has_rank_3_and_point_descriptors_are_worse_conditioned():
    p0 = np.array([0.0, 0.0, 0.8])
    ell = sphere_image(p0, R, K)
    ranks = {}
    for name in DESCRIPTOR_NAMES:
        desc = make_descriptor(name, R)
        s = desc.features_from_ellipse(ell, K)
        sv = np.linalg.svd(desc.interaction_matrix(s, 0.8, K), compute_uv=False)
        ranks[name] = int(np.sum(sv > 1e-9 * sv[0]))
    assert ranks == {"centroid": 2, "line": 5, "triangle": 6, "sphere": 3}


def test_triangle_matrix_is_ill_conditioned_as_design_notes_say():
    """docs/conventions.md, erratum 5: at Z = 0.8 the triangle's point-formula matrix has a
    condition number of about 1000 (the notes measured 1150 / 1.1 at their f)."""
    desc = make_descriptor("triangle", R)
    s = desc.desired(K)
    sv = np.linalg.svd(desc.interaction_matrix(s, 0.8, K), compute_uv=False)
    assert sv[0] / sv[-1] > 300.0


@pytest.mark.parametrize("name", DESCRIPTOR_NAMES)
def test_desired_features_have_zero_pixel_error(name):
    desc = make_descriptor(name, R)
    ell = desc.desired_ellipse(K)
    np.testing.assert_allclose(desc.ellipse_pixel_error(ell, K), 0.0, atol=1e-9)
    np.testing.assert_allclose(ell.center, [K.cx, K.cy], atol=1e-9)
    assert len(desc.desired(K)) == desc.size == len(desc.feature_names)


def test_line_and_triangle_points_lie_on_the_silhouette():
    p0 = np.array([0.15, -0.1, 0.9])
    ell = sphere_image(p0, R, K)
    for name in ("line", "triangle"):
        pts = make_descriptor(name, R).features_from_ellipse(ell, K).reshape(-1, 2)
        if name == "line":
            np.testing.assert_allclose(pts[0], ell.center)
            pts = pts[1:]
        rays = np.column_stack([(pts - K.principal_point) / K.f, np.ones(len(pts))])
        # On the tangent cone: (P0 . r)^2 = (|P0|^2 - R^2) |r|^2.
        residual = (rays @ p0) ** 2 - (p0 @ p0 - R * R) * np.sum(rays**2, axis=1)
        np.testing.assert_allclose(residual, 0.0, atol=1e-12)


def test_sphere_image_centre_matches_closed_form_and_inverse_is_exact():
    for p0 in ([0.2, -0.1, 0.7], [0.5, 0.3, 0.9], [0.0, 0.0, 0.8]):
        p0 = np.array(p0)
        ell = sphere_image(p0, R, K)
        x0, y0, z0 = p0
        scale = z0 / (z0**2 - R**2)  # Closed form of the ellipse centre.
        np.testing.assert_allclose(ell.center, [K.f * x0 * scale + K.cx, K.f * y0 * scale + K.cy])
        np.testing.assert_allclose(sphere_from_ellipse(ell, R, K), p0, rtol=1e-10, atol=1e-12)


def test_unknown_descriptor_is_a_named_error():
    with pytest.raises(InvalidDescriptor, match="unknown descriptor 'square'"):
        make_descriptor("square", R)
