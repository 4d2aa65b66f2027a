"""The QP law: its task Jacobian, its limits as properties, failure handling."""

from types import SimpleNamespace

import mujoco
import numpy as np
import pytest

from qp_servo.camera import CameraIntrinsics, optical_pose, world_to_camera
from qp_servo.laws.base import Observation
from qp_servo.laws.presets import make_factory
from qp_servo.laws.qp.backends import available_solvers
from qp_servo.laws.qp.law import SOLUTION_TOLERANCE
from qp_servo.robots.driver import check_command
from qp_servo.runs.episode import run_episode
from qp_servo.scene.contract import load_scene
from qp_servo.targets.sphere.descriptors import make_descriptor
from qp_servo.targets.sphere.geometry import sphere_image
from qp_servo.targets.sphere.target import SphereTarget

K = CameraIntrinsics.from_fovy(640, 480, 60.0)
R = 0.05
T = 0.02


SCENE = load_scene("sphere_tracking")
QN = SCENE.home


@pytest.fixture(scope="module")
def kin():
    """The Puma as a law sees it (its own model, without the target)."""
    return SCENE.kinematics()


@pytest.fixture(scope="module")
def model(kin):
    return kin.model


class FailingBackend:
    """A QP backend that always fails (the law must fall back, never raise)."""

    def solve(self, problem):
        return None


class OutOfBoundsBackend:
    """A QP backend that reports success with a solution far outside the bounds (what
    DAQP returned on an image with 1e6 px of noise): the law must not use it."""

    def solve(self, problem):
        return np.full(problem.P.shape[0], 1e5)


class RoundOffBackend:
    """A QP backend that reports a fixed Delta q: used just over the velocity bounds, by
    less than the law's solution tolerance (DAQP was once 2.8e-5 of a bound over)."""

    def __init__(self, dq):
        self.dq = np.asarray(dq, dtype=float)

    def solve(self, problem):
        return self.dq.copy()


def sphere_in_camera(model, data, q, target_world):
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    mujoco.mj_camlight(model, data)
    rot, pos = optical_pose(model, data)
    return world_to_camera(target_world, rot, pos)


def detection_of(p_cam):
    """A detection as the vision module gives it, from the exact image of the sphere."""
    ellipse = sphere_image(p_cam, R, K)
    return SimpleNamespace(
        ellipse=ellipse, center=ellipse.center, radius=ellipse.radius, truncated=False
    )


def target_ahead(model, q, offset_cam):
    """A world point at ``offset_cam`` in the optical frame of configuration q."""
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    mujoco.mj_camlight(model, data)
    rot, pos = optical_pose(model, data)
    return pos + rot @ np.asarray(offset_cam)


def test_task_jacobian_matches_finite_differences_of_the_features(model, kin):
    """d s / d q = L(s) J_c(q) for the exact sphere features, with s from the image."""
    law = make_factory("qp")(kin, K, SphereTarget(R), T)
    rng = np.random.default_rng(0)
    data = mujoco.MjData(model)
    desc = law.descriptor
    for _ in range(5):
        q = QN + rng.uniform(-0.3, 0.3, 6)
        target = target_ahead(model, q, [*rng.uniform(-0.15, 0.15, 2), rng.uniform(0.5, 1.2)])

        def s_of(qq, target=target):
            return desc.features_from_ellipse(
                sphere_image(sphere_in_camera(model, data, qq, target), R, K), K
            )

        state = law.feature_state(detection_of(sphere_in_camera(model, data, q, target)))
        analytic = state.interaction @ law.camera_jacobian(q)  # The task's L J_c.
        eps = 1e-6
        numeric = np.column_stack(
            [
                (s_of(q + eps * np.eye(6)[j]) - s_of(q - eps * np.eye(6)[j])) / (2 * eps)
                for j in range(6)
            ]
        )
        np.testing.assert_allclose(analytic, numeric, rtol=1e-5, atol=1e-6 * np.abs(numeric).max())


def test_paper_point_matrices_are_only_approximations_for_the_sphere():
    """Design erratum 5, measured: the centroid's point matrix misses the true derivative
    of the ellipse centre by a little; it is the paper's approximation, not exact."""
    desc = make_descriptor("centroid", R)
    p0 = np.array([0.2, -0.1, 0.6])
    s = desc.features_from_ellipse(sphere_image(p0, R, K), K)
    approx = desc.interaction_matrix(s, p0[2], K)
    from mink import SE3

    def s_after(xi, h):
        pose = SE3.exp(xi * h).inverse()
        p = pose.rotation().as_matrix() @ p0 + pose.translation()
        return desc.features_from_ellipse(sphere_image(p, R, K), K)

    exact = np.column_stack(
        [(s_after(np.eye(6)[i], 1e-6) - s_after(np.eye(6)[i], -1e-6)) / 2e-6 for i in range(6)]
    )
    relative = np.abs(approx - exact).max() / np.abs(exact).max()
    assert 1e-4 < relative < 0.05


@pytest.mark.parametrize("solver", ["daqp", "quadprog", "osqp-persistent"])
@pytest.mark.parametrize("seed", range(4))
def test_qp_never_violates_a_bound_nor_returns_nan(model, kin, solver, seed):
    """Random start configurations and targets in view, random feature noise."""
    if solver not in available_solvers():
        pytest.skip(f"{solver} not installed")
    limits = kin.limits
    rng = np.random.default_rng(seed)
    law = make_factory("qp", solver=solver)(kin, K, SphereTarget(R), T)
    data = mujoco.MjData(model)
    q = np.clip(QN + rng.uniform(-0.6, 0.6, 6), limits.q_min + 0.06, limits.q_max - 0.06)
    target = target_ahead(model, q, [*rng.uniform(-0.2, 0.2, 2), rng.uniform(0.5, 1.5)])
    velocity = rng.normal(0.0, 0.3, 3)
    previous = np.zeros(6)
    for k in range(60):
        p_cam = sphere_in_camera(model, data, q, target + velocity * k * T)
        det = detection_of(p_cam) if p_cam[2] > 0.2 and K.contains(K.project(p_cam)) else None
        cmd = law.compute(Observation(k * T, q.copy(), previous, det))
        qdot = cmd.qdot
        assert np.all(np.isfinite(qdot))
        assert np.all(np.abs(qdot) <= limits.qdot_max * (1 + 1e-9))
        assert np.all(
            np.abs(qdot - previous) <= law.parts.acceleration_limit.a_max * T * (1 + 1e-6) + 1e-9
        )
        q = q + T * qdot
        assert not limits.position_violation(q)
        previous = qdot


def test_a_configuration_past_a_limit_recovers_without_raising(model, kin):
    """The design notes' mink gotcha: a q already past a limit makes a naive QP infeasible."""
    limits = kin.limits
    law = make_factory("qp")(kin, K, SphereTarget(R), T)
    q = QN.copy()
    q[4] = limits.q_max[4] + 0.02  # Past the j5 limit.
    data = mujoco.MjData(model)
    target = target_ahead(model, q, [0.05, 0.0, 0.8])
    cmd = law.compute(
        Observation(0.0, q, np.zeros(6), detection_of(sphere_in_camera(model, data, q, target)))
    )
    assert np.all(np.isfinite(cmd.qdot))
    assert cmd.qdot[4] <= 1e-9  # Never further out.


def test_failed_solves_fall_back_to_a_bounded_deceleration(model, kin):
    law = make_factory("qp", backend=FailingBackend())(kin, K, SphereTarget(R), T)
    law.reset(previous=np.array([0.5, -0.5, 0.2, 1.0, -1.0, 0.1]))
    data = mujoco.MjData(model)
    target = target_ahead(model, QN, [0.0, 0.0, 0.8])
    before = law.previous.copy()
    cmd = law.compute(
        Observation(0.0, QN.copy(), before, detection_of(sphere_in_camera(model, data, QN, target)))
    )
    assert cmd.status == "fallback"
    assert np.all(np.abs(cmd.qdot) <= np.abs(before))
    assert np.all(np.abs(cmd.qdot - before) <= law.parts.acceleration_limit.a_max * T + 1e-12)


def test_a_solution_outside_the_bounds_is_a_failed_solve(model, kin):
    """A backend's "success" that violates G dq <= h is not used: the law falls back
    (counted as a solver failure) and the command stays within the velocity bounds."""
    law = make_factory("qp", backend=OutOfBoundsBackend())(kin, K, SphereTarget(R), T)
    data = mujoco.MjData(model)
    target = target_ahead(model, QN, [0.05, 0.0, 0.8])
    detection = detection_of(sphere_in_camera(model, data, QN, target))
    cmd = law.compute(Observation(0.0, QN.copy(), np.zeros(6), detection))
    assert cmd.status == "fallback"
    assert np.all(np.isfinite(cmd.qdot))
    assert np.all(np.abs(cmd.qdot) <= kin.limits.qdot_max)


def _step_at_the_bounds(model, kin, raw):
    """One step of the qp law, at QN moving at the velocity bounds (so that the
    acceleration rows hold), whose backend reports Delta q ``raw``: (law, command)."""
    law = make_factory("qp", backend=RoundOffBackend(raw))(kin, K, SphereTarget(R), T)
    law.reset(previous=kin.limits.qdot_max.copy())
    data = mujoco.MjData(model)
    target = target_ahead(model, QN, [0.05, 0.0, 0.8])
    detection = detection_of(sphere_in_camera(model, data, QN, target))
    return law, law.compute(Observation(0.0, QN.copy(), law.previous.copy(), detection))


def test_solver_round_off_over_a_velocity_bound_is_clipped_to_it(model, kin):
    """A solution within the solution check's tolerance but over a velocity bound by more
    than a driver accepts is used (status ok), clipped to the bound: the command passes
    the driver's check and never exceeds a bound."""
    limits = kin.limits
    raw = limits.qdot_max * T + 0.5 * SOLUTION_TOLERANCE  # Delta q, rad.
    assert limits.velocity_violation(raw / T)  # Over by more than the driver's tolerance.
    _, cmd = _step_at_the_bounds(model, kin, raw)
    assert cmd.status == "ok"
    assert np.all(np.abs(cmd.qdot) <= limits.qdot_max)
    np.testing.assert_allclose(cmd.qdot, limits.qdot_max, rtol=1e-4)
    check_command(cmd.qdot, limits)  # Raises DriverError if refused.
    assert cmd.diagnostics.active["velocity"] == limits.size  # Every joint at its bound.


def test_a_held_step_after_a_reset_over_the_bounds_is_within_them(model, kin):
    """A law reset from a command over the velocity bounds (what the arm was doing)
    holds, on a step without a new image, a command within them."""
    limits = kin.limits
    law = make_factory("qp")(kin, K, SphereTarget(R), T)
    law.reset(previous=-2.0 * limits.qdot_max)
    cmd = law.compute(Observation(0.0, QN.copy(), law.previous.copy(), None, new_frame=False))
    assert cmd.status == "held"
    assert np.all(np.abs(cmd.qdot) <= limits.qdot_max)
    np.testing.assert_allclose(cmd.qdot, -limits.qdot_max)  # QN is far from every limit.


def test_the_solution_check_is_row_by_row(model, kin):
    """A joint box crossed by 10 x the tolerance is a failed solve, although the
    visibility rows' px (|h| in the hundreds) would hide it in one slack scaled by the
    largest |h_i|."""
    limits = kin.limits
    law, cmd = _step_at_the_bounds(model, kin, limits.qdot_max * T + 10 * SOLUTION_TOLERANCE)
    assert cmd.status == "fallback"
    assert np.all(np.abs(cmd.qdot) <= limits.qdot_max)
    assert np.max(np.abs(law.build_problem(0).h)) > 10.0  # One slack would have hidden it.


def test_huge_pixel_noise_never_exceeds_a_velocity_bound():
    """The fault probe: 1e6 px of noise made DAQP return 5e6 rad/s with status ok."""
    result = run_episode("qp", duration_s=1.0, pixel_noise_px=1e6, seed=0)
    assert result.metrics["velocity_limit_violations"] == 0
    assert result.metrics["nonfinite_commands"] == 0
    assert result.metrics["solver_failures"] > 0  # The bad solutions were counted.


def test_lost_target_decelerates_to_rest_within_bounds(model, kin):
    limits = kin.limits
    law = make_factory("qp")(kin, K, SphereTarget(R), T)
    law.reset(previous=np.array([0.9, -0.9, 0.9, 1.4, -1.4, 1.4]))
    q = QN.copy()
    for k in range(200):
        cmd = law.compute(Observation(k * T, q, law.previous, None))
        assert cmd.status == "lost"
        assert np.all(np.abs(cmd.qdot) <= limits.qdot_max)
        q = q + T * cmd.qdot
    assert np.allclose(cmd.qdot, 0.0)


def test_persistent_osqp_agrees_with_daqp(model, kin):
    laws = {
        s: make_factory("qp", solver=s)(kin, K, SphereTarget(R), T)
        for s in ("daqp", "osqp-persistent")
    }
    data = mujoco.MjData(model)
    q = QN.copy()
    target = target_ahead(model, q, [0.1, -0.05, 0.9])
    for k in range(20):
        det = detection_of(sphere_in_camera(model, data, q, target))
        cmds = {s: law.compute(Observation(k * T, q, np.zeros(6), det)) for s, law in laws.items()}
        np.testing.assert_allclose(cmds["osqp-persistent"].qdot, cmds["daqp"].qdot, atol=1e-6)
        q = q + T * cmds["daqp"].qdot


def test_visibility_limit_rows_are_the_point_law_of_the_extreme_points(model, kin):
    """G rows = -/+ the u (left/right) and v (top/bottom) rows of L_p J_c at each of the
    blob's four extreme points; h = gain x the distances to the margin lines (clipped
    at 0)."""
    from qp_servo.laws.qp.limits.visibility_limit import VisibilityLimit
    from qp_servo.targets.points import point_interaction_matrix

    limit = VisibilityLimit(K, margin_px=20.0, gain=0.5)
    config = __import__("mink").Configuration(model)
    jac = kin.camera_jacobian(QN + 0.1)
    center, radius, depth = np.array([600.0, 100.0]), 30.0, 0.7
    points = center + radius * np.array([[-1, 0], [1, 0], [0, -1], [0, 1]])
    limit.set_points(points, np.full(4, depth), jac)
    g, h = limit.compute_qp_inequalities(config, T)
    lj = point_interaction_matrix(points, depth, K) @ jac
    for i in range(4):
        u_row, v_row = lj[2 * i], lj[2 * i + 1]
        np.testing.assert_allclose(g[4 * i : 4 * i + 4], [-u_row, u_row, -v_row, v_row])
    # Left, right, top, bottom point; each against the left, right, top, bottom margin.
    # The right point (630 px) is already past the right margin (620 px): it may not
    # move further out.
    distances = [
        [550, 50, 80, 360],
        [610, 0, 80, 360],
        [580, 20, 50, 390],
        [580, 20, 110, 330],
    ]
    np.testing.assert_allclose(h, 0.5 * np.array(distances, dtype=float).ravel())


def test_the_braking_bound_stops_a_joint_at_its_margin_within_the_acceleration(kin):
    """A joint driven at full acceleration toward its upper limit, as fast as the
    configuration limit with a braking bound lets it: every step stays reachable within
    the acceleration limit (recursive feasibility), and the joint stops at the margin."""
    import mink

    from qp_servo.laws.qp.limits.hinge_configuration_limit import HingeConfigurationLimit

    a, margin, joint = 20.0, 0.05, 2
    limit = HingeConfigurationLimit(kin, min_distance_from_limits=margin, acceleration=a)
    config = mink.Configuration(kin.model)
    q = np.array(kin.model.qpos0, dtype=float)
    upper = kin.limits.q_max[joint] - margin
    n = len(kin.limits.q_max)
    v = 0.0
    for _ in range(500):
        config.update(q)
        h = limit.compute_qp_inequalities(config, T).h
        v_new = min(v + a * T, h[joint] / T)  # The fastest admissible step up.
        assert v_new >= v - a * T * (1 + 1e-9)  # Reachable within the acceleration.
        v = v_new
        q[joint] += T * v
        assert q[joint] <= upper + 1e-12
    assert upper - q[joint] < 1e-3 and abs(v) < 0.05
    assert len(h) == 2 * n


def test_hinge_configuration_limit_equals_minks(model, kin):
    import mink

    from qp_servo.laws.qp.limits.hinge_configuration_limit import HingeConfigurationLimit

    ours = HingeConfigurationLimit(kin, min_distance_from_limits=0.05)
    theirs = mink.ConfigurationLimit(model, min_distance_from_limits=0.05)
    config = mink.Configuration(model)
    rng = np.random.default_rng(5)
    limits = kin.limits
    for _ in range(10):
        config.update(rng.uniform(limits.q_min, limits.q_max))
        a, b = ours.compute_qp_inequalities(config, T), theirs.compute_qp_inequalities(config, T)
        np.testing.assert_array_equal(a.G, b.G)
        np.testing.assert_allclose(a.h, b.h, rtol=0, atol=1e-15)


@pytest.mark.parametrize("preset", ["qp", "qp-image"])
def test_a_law_takes_joint_positions_as_a_list(model, kin, preset):
    """Observation.q (and image_q) as plain lists, as a user's own loop may give them:
    the same command as from arrays."""
    data = mujoco.MjData(model)
    target = target_ahead(model, QN, [0.05, -0.03, 0.8])
    det = detection_of(sphere_in_camera(model, data, QN, target))
    commands = []
    for as_list in (False, True):
        law = make_factory(preset)(kin, K, SphereTarget(R), T)
        q = list(QN) if as_list else QN.copy()
        image_q = list(QN) if as_list else QN.copy()
        commands.append(law.compute(Observation(0.0, q, np.zeros(6), det, image_q=image_q)).qdot)
    np.testing.assert_allclose(commands[0], commands[1], rtol=0, atol=1e-12)


def test_an_infeasible_visibility_limit_is_dropped_before_the_acceleration_limit(model, kin):
    """The sphere past the image's right margin while the arm already swings it further
    right faster than the acceleration bound can stop in one step: visibility and
    acceleration cannot both hold. The law drops the visibility limit first (status
    relaxed) and keeps |qdot - qdot_prev| <= a_max T."""
    from qp_servo.laws.status import LawStatus

    law = make_factory("qp")(kin, K, SphereTarget(R), T)
    data = mujoco.MjData(model)
    p_cam = sphere_in_camera(model, data, QN, target_ahead(model, QN, [0.55, 0.0, 0.8]))
    det = detection_of(p_cam)
    assert K.width - 20.0 < det.center[0] + det.radius < K.width  # Past the 20 px margin.
    s = law.descriptor.features(det, K)
    # d s_x / d q: s_x grows with the image u. The joint that moves it most, at 0.8 of
    # its bound, in the direction that moves the sphere out.
    rate = (law.descriptor.interaction_matrix(s, p_cam[2], K) @ law.camera_jacobian(QN))[0]
    joint = int(np.argmax(np.abs(rate)))
    previous = np.zeros(6)
    previous[joint] = 0.8 * kin.limits.qdot_max[joint] * np.sign(rate[joint])
    law.reset(previous=previous)
    cmd = law.compute(Observation(0.0, QN.copy(), previous, det))
    assert cmd.status == LawStatus.RELAXED
    a_t = law.parts.acceleration_limit.a_max * T
    assert np.all(np.abs(cmd.qdot - previous) <= a_t * (1 + 1e-6) + 1e-9)


def test_the_configuration_and_acceleration_limits_are_their_formulas_bit_for_bit(kin):
    """h of HingeConfigurationLimit (with its braking bound) and AccelerationLimit,
    computed with fewer array operations, against their docstrings' formulas written
    plainly: the same numbers, for configurations inside and past the margins and for
    a change of period (the per-period constants are recomputed)."""
    import mink

    from qp_servo.laws.qp.limits.acceleration_limit import AccelerationLimit
    from qp_servo.laws.qp.limits.hinge_configuration_limit import HingeConfigurationLimit

    limits, margin, gain = kin.limits, 0.05, 0.95
    a = np.linspace(3.0, 20.0, 6)
    hinge = HingeConfigurationLimit(kin, gain, min_distance_from_limits=margin, acceleration=a)
    accel = AccelerationLimit(a)
    config = mink.Configuration(kin.model)
    rng = np.random.default_rng(11)
    for dt in (T, T, 0.01, T):
        for _ in range(20):
            q = rng.uniform(limits.q_min - 0.1, limits.q_max + 0.1)
            config.update(q)
            d = np.concatenate([limits.q_max - margin - q, q - (limits.q_min + margin)])
            aa = np.concatenate([a, a])
            v_b = -aa * dt + np.sqrt((aa * dt) ** 2 + 2.0 * aa * np.maximum(d, 0.0))
            np.testing.assert_array_equal(
                hinge.compute_qp_inequalities(config, dt).h, np.minimum(gain * d, dt * v_b)
            )
            accel.previous = rng.uniform(-2.0, 2.0, 6)
            upper = dt * (accel.previous + a * dt)
            lower = dt * (accel.previous - a * dt)
            constraint = accel.compute_qp_inequalities(config, dt)
            np.testing.assert_array_equal(constraint.h, np.concatenate([upper, -lower]))
            np.testing.assert_array_equal(constraint.G, np.vstack([np.eye(6), -np.eye(6)]))


def test_the_visibility_limit_keeps_exactly_the_rows_of_the_chosen_borders(model, kin):
    """With a border mask, G and h are the masked rows of the unmasked limit's, bit for
    bit (the sphere keeps each extreme point from its own border only)."""
    import mink

    from qp_servo.laws.qp.limits.visibility_limit import VisibilityLimit

    config = mink.Configuration(model)
    jac = kin.camera_jacobian(QN + 0.1)
    rng = np.random.default_rng(2)
    limit = VisibilityLimit(K, margin_px=20.0, gain=0.5)
    for _ in range(10):
        points = rng.uniform([-20.0, -20.0], [660.0, 500.0], size=(4, 2))
        depths = rng.uniform(0.4, 1.5, 4)
        mask = rng.uniform(size=(4, 4)) < 0.5
        mask[0, 0] = True
        limit.set_points(points, depths, jac)
        g_all, h_all = limit.compute_qp_inequalities(config, T)
        limit.set_points(points, depths, jac, mask)
        g, h = limit.compute_qp_inequalities(config, T)
        np.testing.assert_array_equal(h, h_all[mask.ravel()])
        np.testing.assert_array_equal(g, (np.array(_rows(points, depths, mask)) @ jac))
        np.testing.assert_array_equal(g, g_all[mask.ravel()])


def test_a_border_mask_changed_in_place_is_read_again(model, kin):
    """The limit keeps the pairs of the last mask it was given; a mask array changed in
    place between steps gives the new mask's rows, not the old ones."""
    import mink

    from qp_servo.laws.qp.limits.visibility_limit import VisibilityLimit

    config = mink.Configuration(model)
    jac = kin.camera_jacobian(QN + 0.1)
    points = np.array([[100.0, 100.0], [500.0, 120.0], [320.0, 60.0], [300.0, 400.0]])
    depths = np.full(4, 0.8)
    limit = VisibilityLimit(K, margin_px=20.0, gain=0.5)
    mask = np.eye(4, dtype=bool)
    limit.set_points(points, depths, jac, mask)
    assert len(limit.compute_qp_inequalities(config, T).h) == 4
    mask[:, 0] = True  # Every point kept from the left border as well.
    limit.set_points(points, depths, jac, mask)
    g, h = limit.compute_qp_inequalities(config, T)
    assert len(h) == 7
    np.testing.assert_array_equal(g, np.array(_rows(points, depths, mask)) @ jac)


def test_the_active_rows_are_counted_when_read_and_pickle_as_their_counts(model, kin):
    """A QP step's active-row counts are computed from its own problem on first read
    (then the problem is let go), equal the same counts as a dict, and pickle as one."""
    import pickle

    limits = kin.limits
    _, cmd = _step_at_the_bounds(model, kin, limits.qdot_max * T)
    active = cmd.diagnostics.active
    assert active._counts is None and active._inputs is not None  # Not counted yet.
    assert dict(active) == {"velocity": limits.size}
    assert active._inputs is None  # The problem's arrays are not kept.
    assert active == {"velocity": limits.size}
    restored = pickle.loads(pickle.dumps(cmd.diagnostics))
    assert restored == cmd.diagnostics and type(restored.active) is dict


def _rows(points, depths, mask):
    """The visibility rows written out (the point interaction matrix's u or v row,
    negated towards the left and top borders)."""
    f, rows = K.f, []
    for i, ((pu, pv), z) in enumerate(zip(points, depths, strict=True)):
        u, v = pu - K.cx, pv - K.cy
        u_row = [-f / z, 0.0, u / z, u * v / f, -(f * f + u * u) / f, v]
        v_row = [0.0, -f / z, v / z, (f * f + v * v) / f, -u * v / f, -u]
        for b, row in enumerate([[-x for x in u_row], u_row, [-x for x in v_row], v_row]):
            if mask[i, b]:
                rows.append(row)
    return rows
