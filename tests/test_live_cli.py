"""``qp-servo live`` on the simulated arm (no Franka software): bad input is one line
and exit 2 before anything moves, a run writes the metrics (the simulated loop's keys
and the live ones) and a recording that opens, a missing franky names the extra to
install, and SIGTERM stops the run with 143."""

from __future__ import annotations

import csv
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import mujoco
import pytest
from rerun.chunk import RrdReader

from qp_servo.calibration import save_intrinsics, to_opencv_camera_matrix
from qp_servo.cli.main import main
from qp_servo.live.period_metrics import LIVE_METRIC_KEYS
from qp_servo.metrics import METRIC_KEYS
from qp_servo.rendering.renderer import EyeRenderer
from qp_servo.scene import load_scene, reset_to_home

SIM = ["live", "--driver", "sim", "--scene", "sphere_tracking", "--controller", "qp", "--quiet"]


def run_cli(argv, capsys):
    code = main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--driver", "franka"], "--driver must be franky:HOST or sim"),
        (["--source", "/no/such.avi"], "no such file"),
        (["--source", "0", "--source-fps", "30"], "--source-fps is for --source rendered"),
        (["--source", "0"], "needs its calibration: --intrinsics FILE"),
        (["--camera", "nope"], "no camera 'nope'"),
        (["--intrinsics", "/no/eye.json"], "intrinsics file /no/eye.json: cannot be read"),
        (["--camera-mount", "/no/mount.json"], "mount file /no/mount.json: cannot be read"),
        (["--dry-run", "--move-to-start"], "not in a --dry-run"),
        (["--q0", "0,0,0"], "q0 has 3 values but scene sphere_tracking controls 6 joints"),
        (["--q0", "5,0.785,-3.14,0,0.785,0"], "q0 of joint j1 is 5, outside its range"),
        (["--duration", "-1"], "--duration must be > 0"),
        (["--duration", "1e308"], "duration_s must be at most 3600 s"),
        (["--duration", "1e12"], "duration_s must be at most 3600 s"),
        (["--rate", "1e308"], "rate_hz must be in [1, 1000] Hz"),
        (["--hold-periods", "1e308"], "hold_periods must be at most 50 periods"),
        (["--lost-timeout", "1e308"], "lost_timeout_s must be at most 10 s"),
        (["--scene", "fr3_sphere", "--scenario", "joint_limit"], "is written for scene sphere"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(argv, message, capsys):
    base = ["live", *SIM[3:]] if argv[0] == "--driver" else SIM
    code, _, err = run_cli([*base, *argv], capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("qp-servo: error:") and message in lines[0], err


@pytest.mark.slow
def test_a_run_writes_the_metrics_and_a_recording_that_opens(tmp_path, capsys):
    metrics_path, rrd = tmp_path / "m.json", tmp_path / "live.rrd"
    argv = [*SIM, "--scenario", "circle", "--duration", "1", "--rate", "30"]
    argv += ["--metrics-json", str(metrics_path), "--rrd", str(rrd)]
    code, out, err = run_cli(argv, capsys)
    assert code == 0, err
    assert "live: servoing at 30 Hz on sim" in err
    assert "live: " in err and "late; latency p50" in err
    metrics = json.loads(metrics_path.read_text())
    assert list(metrics)[: len(METRIC_KEYS)] == list(METRIC_KEYS)
    assert set(LIVE_METRIC_KEYS) <= set(metrics)
    assert metrics["driver"] == "sim" and metrics["robot"] == "arm" and metrics["rate_hz"] == 30.0
    assert metrics["steps"] > 15 and metrics["stop_reason"] == "duration"
    assert metrics["joint_limit_violations"] == 0 and metrics["velocity_limit_violations"] == 0
    rerun = Path(sys.executable).with_name("rerun")
    if rerun.is_file():
        proc = subprocess.run([str(rerun), "rrd", "verify", str(rrd)], capture_output=True)
        assert proc.returncode == 0, proc.stderr[-2000:]


def entities_with_rows(path: Path) -> set[str]:
    """The entity paths of a recording that hold rows on a timeline."""
    return {
        chunk.entity_path
        for chunk in RrdReader(path).stream()
        if not chunk.is_static and chunk.to_record_batch().num_rows
    }


@pytest.mark.slow
def test_a_live_recording_holds_the_entities_of_a_simulated_one(tmp_path, capsys):
    """The marker's half turn on the Puma, live on the simulated arm and simulated: both
    recordings hold rows on the same entity paths, the failure events and the QP's
    internals (its active limits, its visibility margin) included."""
    common = ["--scene", "marker_tracking", "--controller", "qp-marker", "--quiet"]
    common += ["--scenario", "marker_rotation_180", "--duration", "1.5"]
    live, simulated = tmp_path / "live.rrd", tmp_path / "run.rrd"
    assert run_cli(["live", "--driver", "sim", *common, "--rrd", str(live)], capsys)[0] == 0
    assert run_cli(["run", *common, "--rrd", str(simulated)], capsys)[0] == 0
    found = entities_with_rows(simulated)
    assert {"/events/log", "/law/active/velocity", "/law/visibility_margin_px"} <= found
    assert entities_with_rows(live) == found


@pytest.mark.slow
def test_without_franky_the_command_says_which_extra_to_install():
    """In a process where ``import franky`` fails (the extra is not installed)."""
    code = (
        "import sys; sys.modules['franky'] = None\n"
        "from qp_servo.cli.main import main\n"
        "sys.exit(main(['live', '--driver', 'franky:127.0.0.1', '--scene', 'fr3_sphere',"
        " '--controller', 'qp', '--quiet']))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "pip install 'qp_servo[franka]'" in lines[0], proc.stderr


@pytest.mark.slow
@pytest.mark.realtime
def test_sigterm_stops_the_run_and_exits_143(tmp_path):
    metrics_path = tmp_path / "m.json"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    cmd = [sys.executable, "-m", "qp_servo", *SIM, "--duration", "forever"]
    cmd += ["--metrics-json", str(metrics_path)]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
    try:
        deadline = time.monotonic() + 120.0
        for line in proc.stderr:
            if "live: servoing" in line or time.monotonic() > deadline:
                break
        time.sleep(1.0)
        proc.send_signal(signal.SIGTERM)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 143
    metrics = json.loads(metrics_path.read_text())
    assert metrics["stop_reason"] == "SIGTERM" and metrics["stop_qdot_after"] < 0.01
    assert metrics["duration_s"] is None


@pytest.mark.slow
def test_an_opencv_camera_runs_through_the_command(tmp_path, capsys):
    """A video file as the camera, with its calibration: the loop servos from its frames
    (the simulated arm does not move the filmed sphere), the ground-truth metrics are
    null, and the recording verifies."""
    scene = load_scene("sphere_tracking")
    model, data = scene.model, mujoco.MjData(scene.model)
    reset_to_home(model, data)
    video, calibration = tmp_path / "eye.avi", tmp_path / "eye.json"
    with EyeRenderer(model) as eye:
        image = eye.render(data)
        intrinsics = eye.intrinsics
    size = (intrinsics.width, intrinsics.height)
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 50.0, size)
    for _ in range(100):
        writer.write(cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    writer.release()
    save_intrinsics(calibration, to_opencv_camera_matrix(intrinsics.matrix), None, size)
    metrics_path, rrd = tmp_path / "m.json", tmp_path / "live.rrd"
    argv = [*SIM, "--source", str(video), "--intrinsics", str(calibration), "--duration", "1"]
    argv += ["--metrics-json", str(metrics_path), "--rrd", str(rrd)]
    code, _, err = run_cli(argv, capsys)
    assert code == 0, err
    metrics = json.loads(metrics_path.read_text())
    assert metrics["camera"] == str(video) and metrics["trajectory"] is None
    assert metrics["center_error_px"] is None and metrics["retreat_m"] is None
    assert metrics["mae_px"] is not None and metrics["mae_px"] < 1.0, "it sees the sphere"
    assert metrics["latency_ms_p50"] > 0.0
    rerun = Path(sys.executable).with_name("rerun")
    if rerun.is_file():
        proc = subprocess.run([str(rerun), "rrd", "verify", str(rrd)], capture_output=True)
        assert proc.returncode == 0, proc.stderr[-2000:]


def test_live_has_help(capsys):
    with pytest.raises(SystemExit) as info:
        main(["live", "--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert "usage: qp-servo live" in out and "docs/real-robot.md" in out


def test_a_marker_runs_table_names_its_error_as_run_does(tmp_path, capsys):
    """The image-error column is the target kind's (``corner`` on a marker) in ``live``
    as in ``run``: the metrics say the target kind."""
    from qp_servo.targets.registry import target_kind

    metrics_path = tmp_path / "m.json"
    argv = ["live", "--driver", "sim", "--scene", "marker_tracking", "--quiet"]
    argv += ["--scenario", "marker_textbook", "--controller", "ibvs-points", "--duration", "0.1"]
    code, out, err = run_cli([*argv, "--metrics-json", str(metrics_path)], capsys)
    assert code == 0, err
    title = target_kind("marker").image_error_name.split()[0]
    assert out.splitlines()[0].split()[:3] == ["controller", "MAE", title]
    assert json.loads(metrics_path.read_text())["target"] == "marker"


@pytest.mark.parametrize("fmt", ["json", "csv"])
def test_stdout_is_the_table_alone_in_json_and_csv(fmt, tmp_path, capsys):
    """The summary line, the events and the "written to" lines go to stderr."""
    argv = [*SIM, "--scenario", "static", "--duration", "0.2", "--format", fmt]
    argv += ["--rrd", str(tmp_path / "live.rrd"), "--metrics-json", str(tmp_path / "m.json")]
    code, out, err = run_cli(argv, capsys)
    assert code == 0, err
    if fmt == "json":
        rows = json.loads(out)
    else:
        table = list(csv.reader(io.StringIO(out)))
        assert all(len(row) == len(table[0]) for row in table), out
        rows = [dict(zip(table[0], row, strict=True)) for row in table[1:]]
    assert [r["controller"] for r in rows] == ["qp"]
    assert "live: " in err and "late; latency p50" in err
    assert "recording written to" in err and "metrics written to" in err
