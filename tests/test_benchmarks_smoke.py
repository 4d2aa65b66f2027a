"""Smoke tests of the benchmark scripts: they run (quick, tiny) and write sane JSON.

Only the shape of the output is checked (keys, finite numbers), never the timings.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from qp_servo.runs.outcome import OUTCOMES

pytestmark = pytest.mark.slow  # Long: CI runs it after the default suite.

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
#: Optional scripts other engineers may add; smoke-tested only if present.
OPTIONAL = (
    "vision_rate.py",
    "recording_overhead.py",
    "render_cost.py",
    "calibration_sim.py",
    "live_latency.py",
)
#: Flags that shrink a quick run further, passed when a script's source defines them.
SHRINK = (("--duration", "0.5"), ("--frames", "10"), ("--repeats", "1"))
TIMEOUT_S = 300


def _run(script: str, tmp_path: Path, *extra: str) -> dict:
    out = tmp_path / f"{Path(script).stem}.json"
    cmd = [sys.executable, str(BENCHMARKS / script), "--quick", "--json", str(out), *extra]
    proc = subprocess.run(
        cmd, capture_output=True, text=True, timeout=TIMEOUT_S, cwd=BENCHMARKS.parent
    )
    assert proc.returncode == 0, f"{script} failed:\n{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}"
    assert proc.stdout.strip(), f"{script} printed nothing"
    return json.loads(out.read_text(encoding="utf-8"))


def _numbers(value, path="$"):
    """(path, number) for every number in a JSON value."""
    if isinstance(value, bool):
        return
    if isinstance(value, int | float):
        yield path, value
    elif isinstance(value, dict):
        for k, v in value.items():
            yield from _numbers(v, f"{path}.{k}")
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _numbers(v, f"{path}[{i}]")


def _assert_finite(data) -> None:
    bad = [p for p, x in _numbers(data) if not math.isfinite(x)]
    assert not bad, f"non-finite numbers at {bad}"


def _assert_number(value, name: str, minimum: float = 0.0) -> None:
    assert isinstance(value, int | float) and not isinstance(value, bool), name
    assert math.isfinite(value) and value >= minimum, f"{name} = {value}"


def test_solve_time_json(tmp_path):
    data = _run("solve_time.py", tmp_path, "--duration", "0.3", "--no-stress")
    _assert_finite(data)
    assert {"solvers", "laws", "qp_over_pinv_step_ratio", "machine"} <= set(data)
    assert "quadprog" in data["solvers"] and "osqp-persistent" in data["solvers"]
    for name, entry in data["solvers"].items():
        for key in (
            "solve_us_median",
            "solve_us_p99",
            "step_us_median",
            "max_abs_dqdot_error",
            "max_bound_violation",
        ):
            _assert_number(entry.get(key), f"solvers.{name}.{key}")
        assert entry["solve_us_median"] > 0.0
        assert entry["step_us_median"] >= entry["solve_us_median"]
    assert data["solvers"]["quadprog"]["max_abs_dqdot_error"] == 0.0  # The reference.
    assert set(data["laws"]) == {"pinv", "resolved_rates", "qp", "qp-image"}
    for name, entry in data["laws"].items():
        _assert_number(entry.get("step_us_median"), f"laws.{name}.step_us_median")
        assert entry["step_us_median"] > 0.0
    _assert_number(data["qp_over_pinv_step_ratio"], "qp_over_pinv_step_ratio")
    assert data["qp_over_pinv_step_ratio"] > 0.0
    assert data["episode"]["replay_matches_capture"] is True
    machine = data["machine"]
    assert machine["cpu"] and machine["python"] and isinstance(machine["versions"], dict)


def test_loop_rate_json(tmp_path):
    data = _run("loop_rate.py", tmp_path, "--duration", "0.2")
    _assert_finite(data)
    assert data["resolution"] == [640, 480]
    assert set(data["modes"]) == {"dynamic", "kinematic"}
    for mode, entry in data["modes"].items():
        for key in ("steps_per_s", "real_time_factor", "wall_s", "sim_s", "step_us_median"):
            _assert_number(entry.get(key), f"{mode}.{key}")
            assert entry[key] > 0.0
        stages = entry["stages"]
        assert set(stages) == {
            "scene",
            "render",
            "detect",
            "law",
            "observe",
            "recording",
            "physics",
            "other",
        }
        for stage, stats in stages.items():
            if stats is None:  # Recording unavailable: reported as n/a.
                assert stage == "recording" and not entry["recording"]["enabled"]
                continue
            for key in ("median_us", "mean_us", "p99_us", "share"):
                _assert_number(stats.get(key), f"{mode}.{stage}.{key}")
        assert stages["render"]["median_us"] > 0.0
        for key in ("step_over_render_only", "step_over_eye_render_only"):
            assert entry[key] > 0.0
    for key in ("render_only_us_median", "eye_render_only_us_median"):
        _assert_number(data[key], key)
    assert data["machine"]["cpu"]


@pytest.mark.parametrize("script", OPTIONAL)
def test_optional_benchmark_json(tmp_path, script):
    if not (BENCHMARKS / script).is_file():
        pytest.skip(f"benchmarks/{script} does not exist")
    source = (BENCHMARKS / script).read_text(encoding="utf-8")
    extra = [x for flag, value in SHRINK if f'"{flag}"' in source for x in (flag, value)]
    data = _run(script, tmp_path, *extra)
    assert isinstance(data, dict) and data, f"{script} wrote no JSON object"
    _assert_finite(data)


def test_compare_rate_json(tmp_path):
    """``compare_rate.py`` reports both wall times and their parallel efficiency."""
    out = tmp_path / "compare_rate.json"
    cmd = [
        sys.executable,
        str(BENCHMARKS / "compare_rate.py"),
        "--duration",
        "0.2",
        "--no-rrd",
        "--repeats",
        "1",
        "--json",
        str(out),
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT_S)
    assert proc.returncode == 0, proc.stderr[-3000:]
    data = json.loads(out.read_text())
    assert data["serial_wall_s"] > 0 and data["parallel_wall_s"] > 0
    cores = data["cores"]
    expected = data["serial_wall_s"] / (data["parallel_wall_s"] * cores)
    assert data["parallel_efficiency"] == pytest.approx(expected)
    assert data["workers"] >= cores and len(data["serial_walls_s"]) == 1


def test_goal_noise_json(tmp_path):
    """At the goal every marker law's loop is stable with no period-two mode (no
    eigenvalue with a negative real part), and the pose filter keeps the corner noise
    out of qp-marker's command: far under its each-frame-pose variant's, on both robots."""
    rows = {(r["robot"], r["law"]): r for r in _run("goal_noise.py", tmp_path)}
    _assert_finite(list(rows.values()))
    for robot in ("free camera", "Puma"):
        filtered, raw = rows[robot, "qp-marker"], rows[robot, "qp-marker, each frame's pose"]
        assert filtered["jitter_rad_s2"] < raw["jitter_rad_s2"] / 20
        assert raw["orbit_share"] > 0.9  # Each frame's tilt noise, executed as an orbit.
        for law in ("ibvs-points", "2.5d", "qp-marker"):
            row = rows[robot, law]
            assert row["max_abs_z_d0"] < 1.0 and row["max_abs_z_d1"] < 1.0
            assert row["min_re_z_d0"] >= -1e-9 and row["min_re_z_d1"] >= -1e-9


@pytest.mark.parametrize("robot", ["free-camera", "arm"])
def test_tracking_acceleration_json(tmp_path, robot):
    """Tracking the marker circle takes joint acceleration: the free camera's ideal
    tracker translates on the circle, ω² r = (2π/8 s)² 0.15 m; qp-marker's steady jitter
    is that motion (within 10 %, over the circle's whole period), not chatter."""
    data = _run("tracking_acceleration.py", tmp_path, "--robot", robot, "--period", "8")
    _assert_finite(data)
    ideal = data["ideal_rms_accel_rad_s2"]
    if robot == "free-camera":
        assert ideal == pytest.approx((2 * math.pi / 8.0) ** 2 * 0.15, rel=0.03)
    assert data["jitter_rad_s2_steady"] == pytest.approx(ideal, rel=0.1)
    assert data["final_translation_error_mm"] < 1.0


def test_start_pose_failures_json(tmp_path):
    """A one-run sweep too short to converge: its failure is rerun and examined."""
    spec = tmp_path / "spec.toml"
    spec.write_text(
        'controllers = ["qp-marker"]\nscenarios = ["marker_start_poses"]\nseeds = [29]\n'
        'robot = "arm"\n[set]\nduration_s = 0.4\n',
        encoding="utf-8",
    )
    sweep = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "qp_servo", "sweep", str(spec), "--out", str(sweep), "--jobs", "1"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT_S)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = tmp_path / "failures.json"
    cmd = [
        sys.executable,
        str(BENCHMARKS / "start_pose_failures.py"),
        str(spec),
        str(sweep),
        "--json",
        str(out),
    ]
    proc = subprocess.run(
        cmd, capture_output=True, text=True, timeout=TIMEOUT_S, cwd=BENCHMARKS.parent
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    data = json.loads(out.read_text(encoding="utf-8"))
    assert data["counts"] == [
        {"controller": "qp-marker", "success": False, "goal_local": False, "runs": 1}
    ]  # Seed 29's goal: reached only from a random restart (docs/markers.md).
    (failure,) = data["failures"]
    # 0.4 s is too short for any law to converge: the rerun gives a failed outcome.
    assert failure["seed"] == 29 and failure["outcome"] in OUTCOMES[1:]
    assert 1 <= failure["nearest_joint"] <= 6 and failure["nearest_distance"] >= 0.0
    assert set(failure["error_px"]) == {"start", "2 s", "4 s", "end"}
    # The summary of the same sweep: its one failed draw counted, the figure written.
    png = tmp_path / "poses.png"
    cmd = [sys.executable, str(BENCHMARKS / "start_pose_sweeps.py"), "--puma", str(sweep)]
    proc = subprocess.run(
        [*cmd, "--png", str(png)], capture_output=True, text=True, timeout=TIMEOUT_S
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "### Puma: 1 draws of qp-marker, 0 of them run by every law" in proc.stdout
    assert "| qp-marker | 1 | 0/1 |" in proc.stdout
    assert png.stat().st_size > 10_000


def test_pnp_refine_json(tmp_path):
    """Every refinement finds the pose of exact corners; the Gauss-Newton and OpenCV's
    LM to 1e-12 rad, IPPE alone only to ~1e-9 (its rotation-vector round trip)."""
    rows = _run("pnp_refine.py", tmp_path)
    _assert_finite(rows)
    for name in ("Gauss-Newton", "ippe+LM", "ippe+LM strict"):
        assert rows[name]["exact_rotation_max_rad"] < 1e-12
    assert rows["ippe"]["exact_rotation_max_rad"] < 1e-8
