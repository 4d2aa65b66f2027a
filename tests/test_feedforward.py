"""The target-motion Kalman filter against a textbook implementation, and its purpose."""

import numpy as np

from qp_servo.laws.qp.estimators.image_filter import TargetMotionFilter

T = 0.02


def textbook(zs, r, q, t):
    """A plain matrix Kalman filter (one coordinate), same model and initialisation."""
    f = np.array([[1.0, t], [0.0, 1.0]])
    h = np.array([[1.0, 0.0]])
    x = np.array([zs[0], 0.0])
    p = np.diag([r, r / t**2])
    out = [x[0]]
    for z in zs[1:]:
        x, p = f @ x, f @ p @ f.T + q
        k = p @ h.T / (h @ p @ h.T + r)
        x = x + (k * (z - h @ x)).ravel()
        p = (np.eye(2) - k @ h) @ p
        out.append(x[0])
    return np.array(out)


def test_filter_equals_a_textbook_kalman_filter():
    rng = np.random.default_rng(0)
    flt = TargetMotionFilter(size=2, period=T, scale=np.array([1.0, 4.0]))
    errors = np.cumsum(rng.normal(0.0, 1.0, (400, 2)), axis=0)
    camera = np.zeros((2, 6))
    q = np.zeros(6)
    got = np.array([flt.update(e, camera, q) for e in errors])
    zs = np.diff(errors, axis=0) / T  # The filter's raw measurements.
    for i in range(2):
        expected = textbook(zs[:, i], flt.r[i], flt.q[i], T)
        np.testing.assert_allclose(got[1:, i], expected, rtol=1e-9, atol=1e-9)


def test_filter_recovers_the_target_motion_net_of_the_camera():
    """Features move at -20 px/s of their own plus what a moving camera adds: the
    filter returns the target's share."""
    rng = np.random.default_rng(1)
    flt = TargetMotionFilter(size=1, period=T, scale=np.array([1.0]), pixel_noise_px=0.5)
    camera = np.array([[30.0, 0.0, 0.0, 0.0, 0.0, 0.0]])  # d e / d q1 = 30 px/rad.
    q, e = np.zeros(6), np.zeros(1)
    estimates = []
    for k in range(300):
        qdot = np.array([0.5 * np.sin(k * T), 0, 0, 0, 0, 0])
        q = q + T * qdot
        e = e + T * (-20.0 + camera @ qdot)
        estimates.append(flt.update(e + rng.normal(0.0, 0.5, 1), camera, q)[0])
    assert abs(np.mean(estimates[150:]) + 20.0) < 1.0
    flt.reset()
    assert flt.estimate[0] == 0.0
