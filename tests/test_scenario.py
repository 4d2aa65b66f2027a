"""Tests of scenarios and their TOML files (qp_servo.scenario)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from qp_servo.exceptions import InvalidScenario
from qp_servo.scenario import (
    MAX_DURATION_S,
    RATE_RANGE_HZ,
    Scenario,
    available_scenarios,
    load_scenario,
    scenarios_dir,
)
from qp_servo.trajectories import Circle, parse_trajectory

#: 0.8 m along the eye camera's optical axis at qn on the Puma.
PUMA_CENTER = (1.45630315, -0.15005, 0.62747573)

SHIPPED = ("circle", "figure8", "static")


def _write(tmp_path: Path, text: str, name: str = "mine.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_defaults() -> None:
    s = Scenario(name="x")
    assert s.q0 is None and s.scene is None  # The scene's home keyframe; any scene.
    assert (s.duration_s, s.rate_hz, s.width, s.height, s.fovy_deg) == (20.0, 50.0, 640, 480, None)
    assert (s.pixel_noise_px, s.latency_steps, s.drop_frames, s.seed) == (0.0, 0, 0.0, 0)
    assert s.kinematic is False
    assert s.dt == pytest.approx(0.02)
    assert s.n_steps == 1000


def test_shipped_scenarios_are_available() -> None:
    assert set(SHIPPED) <= set(available_scenarios())
    assert available_scenarios() == sorted(available_scenarios())


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_scenario_loads(name: str) -> None:
    s = load_scenario(name)
    assert s.name == name
    assert s.description.strip()
    assert s.q0 is None or s.scene == "sphere_tracking"  # Puma-specific q0: Puma scene.
    s.build_trajectory()
    assert load_scenario(str(scenarios_dir() / f"{name}.toml")) == s


@pytest.mark.parametrize("name", available_scenarios())
def test_every_scenario_file_loads(name: str) -> None:
    scenario = load_scenario(name)
    assert scenario.name == name and scenario.description  # Each says what it is for.
    assert Scenario.from_dict(scenario.to_dict()) == scenario


def test_circle_is_the_reference() -> None:
    s = load_scenario("circle")
    traj = s.build_trajectory()
    assert traj == Circle(center=None, radius=0.15, period=8.0, plane="image")
    # Placed at the Puma's start pose it is the circle of the paper reproduction.
    rot = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    placed = traj.anchored(np.array(PUMA_CENTER), rot)
    assert placed == Circle(center=PUMA_CENTER, radius=0.15, period=8.0, plane="image")
    yz = Circle(center=PUMA_CENTER, radius=0.15, period=8.0, plane="yz")
    for t in (0.0, 1.3, 5.0):
        np.testing.assert_allclose(placed.position(t), yz.position(t), atol=1e-15)
    assert (s.duration_s, s.rate_hz) == (20.0, 50.0)


def test_static_starts_off_centre_but_in_view() -> None:
    # At qn the camera sits 0.8 m behind PUMA_CENTER looking along +x, image right
    # = world -y, image down = world -z; f = 240 / tan(30 deg).
    s = load_scenario("static")
    rot = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    placed = s.build_trajectory().anchored(np.array(PUMA_CENTER), rot)
    p = placed.position(0.0) - np.array(PUMA_CENTER)
    f = 240.0 / math.tan(math.radians(30.0))
    depth = 0.8 + p[0]
    du, dv = f * -p[1] / depth, f * -p[2] / depth
    assert math.hypot(du, dv) >= 50.0
    assert abs(du) < 320 - 60 and abs(dv) < 240 - 60


def test_unknown_name_lists_available() -> None:
    with pytest.raises(InvalidScenario, match=r"unknown scenario 'nope' \(available: .*circle"):
        load_scenario("nope")


def test_missing_path() -> None:
    with pytest.raises(InvalidScenario, match="not found"):
        load_scenario("/nonexistent/dir/x.toml")
    with pytest.raises(InvalidScenario, match="not found"):
        load_scenario("nothere.toml")


def test_path_loading_and_name_from_stem(tmp_path: Path) -> None:
    path = _write(tmp_path, 'trajectory = "line:dir=z"\nseed = 3\n', "bob.toml")
    s = load_scenario(path)
    assert s.name == "bob"
    assert s.trajectory == "line:dir=z" and s.seed == 3
    named = _write(tmp_path, 'name = "alice"\n', "other.toml")
    assert load_scenario(str(named)).name == "alice"


def test_seed_reaches_random_trajectory(tmp_path: Path) -> None:
    path = _write(tmp_path, 'trajectory = "random"\nseed = 11\n')
    assert load_scenario(path).build_trajectory() == parse_trajectory("random:seed=11")


BAD_TOML = [
    ("duration_s = \n", "cannot parse scenario file"),
    ("this is not toml", "cannot parse scenario file"),
    ('colour = "red"\n', "unknown scenario key 'colour'"),
    ("q0 = []\n", r"q0 must hold at least one joint position"),
    ('q0 = [0, 1, 2, 3, 4, "x"]\n', "q0 must hold finite numbers"),
    ("q0 = 1.0\n", "q0 must be an array"),
    ('q0 = "qn"\n', "q0 must be an array"),
    ("duration_s = 0\n", "duration_s must be > 0"),
    ("duration_s = -1.0\n", "duration_s must be > 0"),
    ('duration_s = "20"\n', "duration_s must be a finite number"),
    ("duration_s = nan\n", "duration_s must be a finite number"),
    ("duration_s = true\n", "duration_s must be a finite number"),
    ("rate_hz = 0\n", "rate_hz must be > 0"),
    ("duration_s = 1e308\n", r"duration_s must be at most 3600 s \(got 1e\+308\)"),
    ("duration_s = 1e12\n", "duration_s must be at most 3600 s"),
    ("rate_hz = 1e308\n", r"rate_hz must be in \[1, 1000\] Hz \(got 1e\+308\)"),
    ("rate_hz = 1e-300\n", r"rate_hz must be in \[1, 1000\] Hz"),
    ("pixel_noise_px = -0.5\n", "pixel_noise_px must be >= 0"),
    ("latency_steps = -1\n", "latency_steps must be >= 0"),
    ("latency_steps = 1.5\n", "latency_steps must be an integer"),
    ("drop_frames = 1.0\n", r"drop_frames must be in \[0, 1\)"),
    ("drop_frames = -0.1\n", r"drop_frames must be in \[0, 1\)"),
    ("seed = -3\n", "seed must be >= 0"),
    ("seed = 1.0\n", "seed must be an integer"),
    ('kinematic = "yes"\n', "kinematic must be true or false"),
    ("kinematic = 1\n", "kinematic must be true or false"),
    ("width = 0\n", "width must be > 0"),
    ("height = 480.0\n", "height must be an integer"),
    ("fovy_deg = 180\n", r"fovy_deg must be in \[2, 150\]"),
    ("fovy_deg = 0\n", r"fovy_deg must be in \[2, 150\]"),
    ("fovy_deg = 179.9\n", r"fovy_deg must be in \[2, 150\]"),
    ('name = ""\n', "name must be a non-empty string"),
    ("name = 3\n", "name must be a non-empty string"),
    ("description = 3\n", "description must be a string"),
    ("trajectory = 3\n", "trajectory must be a spec string"),
    ('trajectory = "sqaure"\n', "bad trajectory: unknown trajectory 'sqaure'"),
    ('trajectory = "circle:radius=-1"\n', "radius must be > 0"),
    ("[table]\nx = 1\n", "unknown scenario key 'table'"),
]


@pytest.mark.parametrize(("text", "message"), BAD_TOML)
def test_bad_toml_raises(tmp_path: Path, text: str, message: str) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(InvalidScenario, match=message) as info:
        load_scenario(path)
    assert "\n" not in str(info.value)
    assert str(path) in str(info.value)


def test_non_utf8_file(tmp_path: Path) -> None:
    path = tmp_path / "bin.toml"
    path.write_bytes(b'description = "\xff\xfe"\n')
    with pytest.raises(InvalidScenario, match="cannot parse"):
        load_scenario(path)


def test_unreadable_file(tmp_path: Path) -> None:
    folder = tmp_path / "dir.toml"
    folder.mkdir()
    with pytest.raises(InvalidScenario):
        load_scenario(folder)


def test_overrides_replace_and_keep() -> None:
    base = load_scenario("circle")
    s = base.with_overrides(duration_s=5, pixel_noise_px=1.5, seed=None, trajectory="figure8")
    assert s.duration_s == 5.0 and isinstance(s.duration_s, float)
    assert s.pixel_noise_px == 1.5
    assert s.seed == base.seed
    assert s.trajectory == "figure8"
    assert s.name == base.name and s.q0 == base.q0
    assert base.duration_s == 20.0  # unchanged
    assert base.with_overrides() == base
    assert base.with_overrides(q0=[0, 0, 0, 0, 0, 0]).q0 == (0.0,) * 6


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"duration": 5}, "unknown scenario field 'duration'"),
        ({"duration_s": 0}, "duration_s must be > 0"),
        ({"rate_hz": -50}, "rate_hz must be > 0"),
        ({"latency_steps": -1}, "latency_steps must be >= 0"),
        ({"drop_frames": 1}, "drop_frames must be in"),
        ({"q0": ()}, "q0 must hold at least one"),
        ({"trajectory": "circle:radius=0"}, "bad trajectory"),
        ({"kinematic": "no"}, "kinematic must be true or false"),
    ],
)
def test_overrides_validate(overrides: dict, message: str) -> None:
    with pytest.raises(InvalidScenario, match=message):
        load_scenario("circle").with_overrides(**overrides)


def test_direct_construction_validates() -> None:
    with pytest.raises(InvalidScenario, match="scenario 'x': duration_s must be > 0"):
        Scenario(name="x", duration_s=0)


def test_to_dict_is_json_and_round_trips() -> None:
    for name in SHIPPED:
        s = load_scenario(name).with_overrides(pixel_noise_px=0.5, kinematic=True)
        d = s.to_dict()
        assert json.loads(json.dumps(d)) == d
        assert Scenario.from_dict(d) == s
        unset = {k for k in Scenario.__dataclass_fields__ if getattr(s, k) is None}
        assert set(d) == set(Scenario.__dataclass_fields__) - unset


def test_from_dict_needs_a_name() -> None:
    with pytest.raises(InvalidScenario, match="no name"):
        Scenario.from_dict({"duration_s": 3.0})
    assert Scenario.from_dict({}, default_name="anon").name == "anon"


def test_the_duration_and_rate_bounds_admit_their_edges() -> None:
    s = Scenario(name="edges", duration_s=MAX_DURATION_S, rate_hz=RATE_RANGE_HZ[1])
    assert s.n_steps == round(MAX_DURATION_S * RATE_RANGE_HZ[1])
    assert Scenario(name="slow", rate_hz=RATE_RANGE_HZ[0]).dt == 1.0 / RATE_RANGE_HZ[0]
