"""Tests of the target trajectories and their spec strings (qp_servo.targets)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from qp_servo.exceptions import InvalidTrajectory, QpServoError
from qp_servo.trajectories import (
    PLANE_AXES,
    TRAJECTORY_NAMES,
    Circle,
    Jump,
    Line,
    Trajectory,
    parse_trajectory,
)

#: The Puma's default centre: 0.8 m along the eye camera's axis at qn, where the
#: optical axes are image right = world -y, image down = world -z, forward = world +x.
DEFAULT_CENTER = (1.45630315, -0.15005, 0.62747573)
QN_ROTATION = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def placed(spec: str, seed: int = 0) -> Trajectory:
    """A parsed trajectory placed for the Puma's camera at qn (as the loop does)."""
    return parse_trajectory(spec, seed=seed).anchored(np.array(DEFAULT_CENTER), QN_ROTATION)


SPECS = [
    "static",
    "static:center=1.4;-0.2;0.7",
    "line",
    "line:dir=z,amplitude=0.1,period=6",
    "line:dir=1;-2;0.5,center=1;0;0.5",
    "line:dir=-x",
    "circle",
    "circle:radius=0.1,period=5,plane=xy,phase=90",
    "circle:plane=xz,center=1.5;0;0.6",
    "figure8",
    "figure8:amplitude=0.2,period=12,plane=xz",
    "random",
    "random:amplitude=0.05,period=4,axes=xyz,seed=7",
    "random:axes=z",
    "jump",
    "jump:offset=0.1,period=2.5,axis=z",
    "jump:axis=0;1;1",
]

TIMES = np.linspace(0.0, 20.0, 401)


def _smooth_specs() -> list[str]:
    return [s for s in SPECS if not s.startswith("jump")]


def test_names_match_parsers() -> None:
    assert TRAJECTORY_NAMES == ("static", "line", "circle", "figure8", "random", "jump")
    for name in TRAJECTORY_NAMES:
        traj = placed(name)
        assert isinstance(traj, Trajectory)
        assert traj.name == name


@pytest.mark.parametrize("spec", SPECS)
def test_shapes_and_finiteness(spec: str) -> None:
    traj = placed(spec)
    for t in (0.0, 0.37, 5.0, 19.99):
        p, v = traj.position(t), traj.velocity(t)
        assert p.shape == (3,) and v.shape == (3,)
        assert np.all(np.isfinite(p)) and np.all(np.isfinite(v))


@pytest.mark.parametrize("spec", _smooth_specs())
def test_velocity_matches_finite_difference(spec: str) -> None:
    traj = placed(spec)
    h = 1e-5
    for t in TIMES:
        fd = (traj.position(t + h) - traj.position(t - h)) / (2 * h)
        np.testing.assert_allclose(traj.velocity(t), fd, atol=1e-7)


@pytest.mark.parametrize("spec", _smooth_specs())
def test_positions_are_continuous(spec: str) -> None:
    traj = placed(spec)
    dt = 1e-3
    ts = np.arange(0.0, 20.0, dt)
    ps = np.array([traj.position(t) for t in ts])
    vmax = max(np.linalg.norm(traj.velocity(t)) for t in ts)
    steps = np.linalg.norm(np.diff(ps, axis=0), axis=1)
    assert steps.max() <= vmax * dt * 1.01 + 1e-12


def test_default_center_and_static() -> None:
    traj = placed("static")
    np.testing.assert_array_equal(traj.position(3.0), DEFAULT_CENTER)
    np.testing.assert_array_equal(traj.velocity(3.0), np.zeros(3))


@pytest.mark.parametrize("plane", ["yz", "xy", "xz"])
def test_circle_radius_period_plane(plane: str) -> None:
    radius, period = 0.12, 6.0
    center = np.array([1.5, -0.1, 0.6])
    traj = placed(f"circle:radius={radius},period={period},plane={plane},center=1.5;-0.1;0.6")
    e1, e2 = (np.array(e) for e in PLANE_AXES[plane])
    normal = np.cross(e1, e2)
    for t in TIMES:
        d = traj.position(t) - center
        assert np.linalg.norm(d) == pytest.approx(radius, abs=1e-12)
        assert abs(d @ normal) < 1e-12
        assert np.linalg.norm(traj.velocity(t)) == pytest.approx(2 * math.pi * radius / period)
    for t in (0.0, 1.3, 4.1):
        np.testing.assert_allclose(traj.position(t + period), traj.position(t), atol=1e-12)
    # Not periodic with any shorter period: a quarter period moves by r * sqrt(2).
    quarter = np.linalg.norm(traj.position(period / 4) - traj.position(0.0))
    assert quarter == pytest.approx(radius * math.sqrt(2))


def test_circle_default_faces_camera_and_starts_at_image_right() -> None:
    traj = Circle().anchored(np.array(DEFAULT_CENTER), QN_ROTATION)
    assert (traj.radius, traj.period, traj.plane) == (0.15, 8.0, "yz")
    np.testing.assert_allclose(traj.position(0.0) - DEFAULT_CENTER, [0.0, -0.15, 0.0])
    # Counter-clockwise as seen from the camera (image right, then image up = world +z).
    assert traj.velocity(0.0)[2] > 0
    assert np.all(np.array([traj.position(t)[0] for t in TIMES]) == DEFAULT_CENTER[0])


def test_circle_phase_in_degrees() -> None:
    traj = placed("circle:phase=90")
    np.testing.assert_allclose(traj.position(0.0) - DEFAULT_CENTER, [0.0, 0.0, 0.15], atol=1e-15)


def test_line_amplitude_and_direction() -> None:
    traj = placed("line:dir=3;4;0,amplitude=0.2,period=4")
    np.testing.assert_allclose(traj.position(0.0), DEFAULT_CENTER)
    np.testing.assert_allclose(traj.position(1.0) - DEFAULT_CENTER, [0.12, 0.16, 0.0])
    np.testing.assert_allclose(traj.position(3.0) - DEFAULT_CENTER, [-0.12, -0.16, 0.0])


def test_figure8_extent_and_crossing() -> None:
    traj = placed("figure8:amplitude=0.2,period=10")
    ds = np.array([traj.position(t) - DEFAULT_CENTER for t in np.linspace(0, 10, 2001)])
    assert np.allclose(ds[:, 0], 0.0)
    assert np.abs(ds[:, 1]).max() == pytest.approx(0.2, rel=1e-5)
    assert np.abs(ds[:, 2]).max() == pytest.approx(0.1, rel=1e-5)
    np.testing.assert_allclose(traj.position(0.0), DEFAULT_CENTER)
    np.testing.assert_allclose(traj.position(5.0), DEFAULT_CENTER, atol=1e-15)


def test_random_is_deterministic_per_seed() -> None:
    a = placed("random", seed=3)
    b = placed("random", seed=3)
    c = placed("random", seed=4)
    pa = np.array([a.position(t) for t in TIMES])
    pb = np.array([b.position(t) for t in TIMES])
    pc = np.array([c.position(t) for t in TIMES])
    np.testing.assert_array_equal(pa, pb)
    assert np.abs(pa - pc).max() > 1e-3
    assert a == b and a != c


def test_random_seed_in_spec_wins() -> None:
    assert placed("random:seed=9", seed=1).seed == 9
    assert placed("random", seed=1).seed == 1
    assert placed("circle", seed=1) == placed("circle")


@pytest.mark.parametrize("seed", range(5))
def test_random_stays_within_amplitude_on_its_axes(seed: int) -> None:
    amplitude = 0.07
    traj = placed(f"random:amplitude={amplitude},axes=yz,seed={seed}")
    ds = np.array([traj.position(t) - DEFAULT_CENTER for t in np.linspace(0, 200, 20001)])
    assert np.all(ds[:, 0] == 0.0)
    assert np.abs(ds[:, 1:]).max() <= amplitude
    # It uses a fair part of its range.
    assert np.abs(ds[:, 1:]).max() > 0.3 * amplitude


def test_random_axes_share_the_motion() -> None:
    yz = placed("random:axes=yz,seed=2")
    xyz = placed("random:axes=zyx,seed=2")
    assert parse_trajectory("random:axes=zyx,seed=2").spec == "random:axes=xyz,seed=2"
    for t in (0.0, 3.3, 11.0):
        np.testing.assert_array_equal(yz.position(t)[1:], xyz.position(t)[1:])


def test_jump_steps_and_discontinuities() -> None:
    traj = placed("jump:offset=0.1,period=2,axis=-z")
    center = np.array(DEFAULT_CENTER)
    down = center + [0.0, 0.0, -0.1]
    np.testing.assert_allclose(traj.position(0.0), center)
    np.testing.assert_allclose(traj.position(1.999), center)
    np.testing.assert_allclose(traj.position(2.0), down)
    np.testing.assert_allclose(traj.position(3.5), down)
    np.testing.assert_allclose(traj.position(4.0), center)
    np.testing.assert_allclose(traj.position(-1.0), center)
    assert traj.discontinuities(7.0) == (2.0, 4.0, 6.0)
    assert traj.discontinuities(0.0) == ()
    assert placed("circle").discontinuities(20.0) == ()
    for t in TIMES:
        np.testing.assert_array_equal(traj.velocity(t), np.zeros(3))
    # Piecewise constant: the finite difference is zero away from the jumps.
    h = 1e-5
    jumps = np.array(traj.discontinuities(21.0))
    for t in TIMES:
        if np.min(np.abs(jumps - t)) > 2 * h:
            fd = (traj.position(t + h) - traj.position(t - h)) / (2 * h)
            np.testing.assert_array_equal(fd, np.zeros(3))


def test_jump_defaults() -> None:
    traj = Jump().anchored(np.array(DEFAULT_CENTER), QN_ROTATION)
    assert (traj.offset, traj.period) == (0.15, 4.0)
    assert np.linalg.norm(traj.position(4.0) - traj.position(0.0)) == pytest.approx(0.15)


@pytest.mark.parametrize("spec", SPECS)
def test_spec_round_trips(spec: str) -> None:
    traj = placed(spec, seed=5)
    again = placed(traj.spec)
    assert again == traj
    assert again.spec == traj.spec
    for t in (0.0, 1.7, 13.0):
        np.testing.assert_array_equal(again.position(t), traj.position(t))


def test_spec_leaves_out_defaults_but_keeps_seed() -> None:
    assert parse_trajectory("circle:radius=0.15,period=8,plane=yz").spec == "circle"
    assert parse_trajectory("random").spec == "random:seed=0"
    assert parse_trajectory(" Circle : Radius = 0.1 ").spec == "circle:radius=0.1"


def test_constructed_objects_round_trip() -> None:
    traj = Line(center=[1, 2, 3], direction=(0.0, 0.0, -2.0), amplitude=0.3)
    assert traj.center == (1.0, 2.0, 3.0)
    assert placed(traj.spec) == traj


@pytest.mark.parametrize("spec", SPECS)
def test_describe_is_json(spec: str) -> None:
    traj = placed(spec)
    info = traj.describe()
    assert info["kind"] == traj.name and info["spec"] == traj.spec
    json.dumps(info)


def test_describe_reports_unit_direction() -> None:
    info = placed("line:dir=0;3;4").describe()
    np.testing.assert_allclose(info["dir"], [0.0, 0.6, 0.8])


BAD_SPECS = [
    ("", "empty"),
    ("   ", "empty"),
    ("sqaure", "unknown trajectory 'sqaure' (choose from: static, line, circle"),
    ("sqaure:radius=1", "unknown trajectory 'sqaure'"),
    ("circle:", "nothing after ':'"),
    ("circle:radius", "expected key=value"),
    ("circle:=0.1", "expected key=value"),
    ("circle:radius=0.1,", "expected key=value"),
    ("circle:radus=0.1", "unknown key 'radus' for circle"),
    ("static:radius=0.1", "unknown key 'radius' for static"),
    ("circle:seed=1", "unknown key 'seed'"),
    ("circle:radius=abc", "radius: not a number"),
    ("circle:radius=", "radius: not a number"),
    ("circle:radius=nan", "not a finite number"),
    ("circle:period=inf", "not a finite number"),
    ("circle:radius=0", "radius must be > 0"),
    ("circle:radius=-0.1", "radius must be > 0"),
    ("circle:period=0", "period must be > 0"),
    ("circle:period=-8", "period must be > 0"),
    ("circle:radius=0.1,radius=0.2", "given twice"),
    ("circle:plane=yx", "unknown plane 'yx'"),
    ("circle:plane=xyz", "unknown plane"),
    ("circle:center=1;2", "expected three numbers"),
    ("circle:center=1;2;3;4", "expected three numbers"),
    ("circle:center=1,2,3", "center: expected three numbers x;y;z, got '1'"),
    ("circle:center=1;x;3", "not a number"),
    ("circle:phase=nan", "not a finite number"),
    ("line:amplitude=0", "amplitude must be > 0"),
    ("line:dir=w", "expected x, y, z, -x, -y, -z or a vector"),
    ("line:dir=0;0;0", "dir must be a non-zero vector"),
    ("line:direction=y", "unknown key 'direction'"),
    ("figure8:amplitude=-1", "amplitude must be > 0"),
    ("figure8:period=0", "period must be > 0"),
    ("random:seed=-1", "seed: expected a non-negative integer"),
    ("random:seed=1.5", "seed: expected a non-negative integer"),
    ("random:axes=w", "expected distinct letters of 'xyz'"),
    ("random:axes=yy", "expected distinct letters"),
    ("random:amplitude=0", "amplitude must be > 0"),
    ("jump:offset=0", "offset must be > 0"),
    ("jump:offset=-0.1", "offset must be > 0"),
    ("jump:period=0", "period must be > 0"),
    ("jump:axis=q", "axis: expected x, y, z"),
    ("jump:axis=0;0;0", "axis must be a non-zero vector"),
]


@pytest.mark.parametrize(("spec", "message"), BAD_SPECS)
def test_bad_specs_raise(spec: str, message: str) -> None:
    with pytest.raises(InvalidTrajectory) as info:
        placed(spec)
    text = str(info.value)
    assert message in text
    assert "\n" not in text
    assert isinstance(info.value, QpServoError)


@pytest.mark.parametrize(
    "make",
    [
        lambda: Circle(radius=0.0),
        lambda: Circle(plane="ab"),
        lambda: Circle(center=(1.0, 2.0)),
        lambda: Circle(center="abc"),
        lambda: Line(direction=(0.0, 0.0, 0.0)),
        lambda: Jump(period=-1.0),
        lambda: Circle(radius=True),
    ],
)
def test_direct_construction_validates(make) -> None:
    with pytest.raises(InvalidTrajectory):
        make()
