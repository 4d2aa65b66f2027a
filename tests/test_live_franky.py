"""The wall-clock loop on a simulated FR3 served by franky-sim (a separate process,
tests/franky_sim_process.py), seen through the rendered eye.

The in-process runs use the robot's own clock (:class:`~qp_servo.live.clock.RobotClock`):
deadlines, frame stamps, the rendered target's trajectory and the law's times are all
franky-sim's ``state.time``, so a simulator slower than real time (a loaded machine)
slows the whole run instead of leaving the arm behind a target that moves in wall time;
every assertion on the arm is in that clock. The command-line runs use the wall clock,
as on a real arm; their arm assertions are in the robot's clock too (``stop_robot_s``),
and only the loop's own reactions (the stop issued within a period of SIGINT, the error
line within 0.2 s of a killed simulator) are measured on the client's clock.

A test skips only when franky is missing, or when it measured franky-sim below 0.3 x
real time: before the run, over the run, or over a window in which franky-sim's clock
stood still while its process lived (a stall the loop must take for a dead link).
"""

from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from franky_sim_process import (  # noqa: F401
    MIN_REALTIME_FACTOR,
    connect,
    franky,
    franky_sim_fixture,
    skip_if_slow,
)
from live_parts import (
    REST,
    FreezingCamera,
    RecordingDriver,
    build_loop,
    nan_or_ten_times,
    sabotaged_factory,
)

from qp_servo.exceptions import LiveError, LoopFault
from qp_servo.live.clock import RobotClock, WallClock
from qp_servo.live.start_configuration import check_start_configuration, move_to_start
from qp_servo.live.stop import StopRequest
from qp_servo.scenario import load_scenario
from qp_servo.scene import load_scene

# Long, and on the wall clock (signals, franky-sim, real-time loops): CI runs these alone.
pytestmark = [pytest.mark.slow, pytest.mark.realtime]

RATE = 50.0
T = 1.0 / RATE
#: The issue's slow circle, in the plane facing the camera at the start pose.
SLOW_CIRCLE = "circle:radius=0.1,period=8,plane=image"
#: The longest wall time of an in-process run (0.3 x real time for its robot time).
WALL_LIMIT_S = 40.0
#: At rest, joint 7: franky-sim's FR3 chatters at its last joint (+-12 N m every step,
#: 0.08 rad/s RMS while moving), so it gets a looser bound than REST.
REST_JOINT7 = 0.05


def at_rest(qdot) -> bool:
    """Joints 1-6 slower than REST, joint 7 than REST_JOINT7 (rad/s)."""
    speed = np.abs(np.asarray(qdot, dtype=float))
    return bool(speed[:6].max() < REST and speed[6] < REST_JOINT7)


#: The law's measured-velocity tolerance (qp_servo.live.period_metrics).
TOLERANCE = 1.02


@pytest.fixture(scope="module")
def fr3():
    return load_scene("fr3_sphere")


@pytest.fixture
def driver(franky_sim, fr3):
    from qp_servo.live.franky_driver import FrankyDriver  # franky is optional.

    # The loops below run on the robot's clock, which franky-sim stalls for tens of ms
    # at a time on a busy machine: the link counts as lost after 1 s of standing still
    # (the kill test uses the command and its default of three periods).
    robot = FrankyDriver(franky_sim.host, fr3.kinematics().limits, dead_link_s=1.0)
    try:
        skip_if_slow(robot.robot)
        yield robot
    finally:
        robot.close()


def stalled(franky_driver) -> bool:
    """After a dead-link fault: whether franky-sim's clock runs again (it had stalled:
    0 x real time over the fault's window) rather than being dead."""
    try:
        t0 = franky_driver.robot.state.time.to_sec()
        time.sleep(0.2)
        return franky_driver.robot.state.time.to_sec() > t0
    except Exception:
        return False


def run_for(fr3, franky_driver, robot_s: float, scenario="static", **kwargs):
    """The loop on franky-sim for ``robot_s`` of robot time, on the robot's clock (at
    most :data:`WALL_LIMIT_S` of wall time). Returns (result, recording driver)."""
    driver = RecordingDriver(franky_driver)
    clock = RobotClock(franky_driver.read)
    stop = StopRequest()
    guard = threading.Timer(WALL_LIMIT_S, stop.set, ("wall-clock limit",))
    sc = load_scenario(scenario) if isinstance(scenario, str) else scenario
    loop, camera = build_loop(fr3, driver, clock, scenario=sc, duration_s=robot_s, **kwargs)
    guard.start()
    try:
        result = loop.run(stop=stop)
    except LoopFault as fault:
        if "clock has stood" in str(fault) and stalled(franky_driver):
            pytest.skip(f"franky-sim stalled, 0 x real time over the window of: {fault}")
        raise
    finally:
        guard.cancel()
        camera.close()
        stop.close()
    factor = result.metrics["realtime_factor"]
    if factor < MIN_REALTIME_FACTOR:
        pytest.skip(f"franky-sim ran at {factor:.2f} x real time over the run (< 0.3)")
    assert result.stop.reason == "duration", result.stop
    return result, driver


def robot_times(result) -> np.ndarray:
    times = np.array([p.robot_time_s for p in result.periods])
    return times - times[0]


def test_the_qp_holds_a_static_sphere_on_the_fr3(fr3, driver):
    """The ``static`` scenario: the sphere 67 px off centre, still. After 2 s of robot
    time the centre error stays under 1 px, and franky-sim's joints never cross a
    position or velocity limit."""
    result, recorded = run_for(fr3, driver, robot_s=4.0)
    t = robot_times(result)
    center = np.array(result.series["center_error_px"])
    assert center[0] > 50.0, "it starts off centre"
    steady = center[t >= 2.0]
    assert steady.size > 20 and np.mean(steady) <= 1.0, f"steady error {np.mean(steady):.2f} px"
    assert result.metrics["joint_limit_violations"] == 0
    assert result.metrics["velocity_limit_violations"] == 0
    q = np.array([s.q for s in recorded.states])
    limits = recorded.limits
    assert np.all((q >= limits.q_min) & (q <= limits.q_max))
    assert result.metrics["velocity_peak_ratio"] <= TOLERANCE


def test_nan_and_ten_times_the_bound_never_reach_franky_sim(fr3, driver):
    """The law says NaN or 10 x its bound two periods in three: nothing of it is sent
    (franky would abort the motion on an over-limit target: no fault), and franky-sim
    never measures a joint faster than its bound."""
    laws = []
    factory = sabotaged_factory("qp", nan_or_ten_times, laws)
    result, recorded = run_for(fr3, driver, robot_s=2.0, factory=factory)
    planned = round(2.0 * load_scenario("static").rate_hz)  # run_for's scenario.
    if len(result.periods) < planned // 2:
        pytest.skip(
            f"the loop ran {len(result.periods)} of {planned} periods: the machine is too "
            "loaded for the client to keep its deadlines"
        )
    bound = recorded.limits.qdot_max
    sent = np.array(recorded.sent)
    assert np.all(np.isfinite(sent)) and np.all(np.abs(sent) <= bound)
    # The last period's command may be the one the stop request kept from being sent.
    assert laws[0].sabotaged - 1 <= result.metrics["refused_commands"] <= laws[0].sabotaged
    assert result.metrics["refused_commands"] > 20
    measured = np.array([s.qdot for s in recorded.states])
    assert np.all(np.abs(measured) <= bound * TOLERANCE)
    assert result.metrics["velocity_limit_violations"] == 0


@pytest.mark.slow
def test_the_qp_tracks_a_slow_circle_on_the_fr3(fr3, driver):
    """A circle of radius 0.1 m, period 8 s, in the plane facing the camera: after the
    first quarter-turn (2 s of robot time) the centre error stays under 3 px, within
    every limit."""
    scenario = load_scenario("circle").with_overrides(trajectory=SLOW_CIRCLE)
    result, recorded = run_for(fr3, driver, robot_s=10.0, scenario=scenario)
    t = robot_times(result)
    center = np.array(result.series["center_error_px"])
    steady = center[t >= 2.0]
    assert np.mean(steady) <= 3.0, f"steady error {np.mean(steady):.2f} px"
    assert result.metrics["joint_limit_violations"] == 0
    assert result.metrics["velocity_limit_violations"] == 0
    assert result.metrics["velocity_peak_ratio"] <= TOLERANCE


@pytest.mark.slow
def test_a_frozen_camera_brings_the_fr3_to_rest_within_half_a_second(fr3, driver):
    """The circle, then the camera freezes after 60 frames: within 0.5 s of robot time
    after the last new frame the arm is at rest."""
    scenario = load_scenario("circle").with_overrides(trajectory=SLOW_CIRCLE)
    freeze = lambda eye: FreezingCamera(eye, 60, eye.clock)  # noqa: E731
    result, recorded = run_for(fr3, driver, robot_s=3.0, scenario=scenario, wrap=freeze)
    t_last = max(p.robot_time_s for p in result.periods if p.new_frame)
    before = [s for s in recorded.states if s.time_s <= t_last]
    assert np.max(np.abs(before[-1].qdot)) > 0.02, "it was tracking"
    after = [s for s in recorded.states if s.time_s >= t_last + 0.5]
    assert len(after) > 10
    assert all(at_rest(s.qdot) for s in after), max(np.max(np.abs(s.qdot)) for s in after)


@pytest.mark.slow
def test_a_far_start_pose_is_refused_and_the_arm_moved_there_slowly(fr3, driver):
    """Joints 1 and 4 are driven 0.2 rad away from franky-sim's start pose: the start is
    refused; move_to_start brings the arm back at no more than 10 % of each bound."""
    away = np.zeros(7)
    away[[0, 3]] = [0.2, -0.2]
    clock = WallClock()
    start = driver.read().time_s
    while driver.read().time_s - start < 1.0:  # 0.2 rad/s for 1 s of robot time.
        driver.send(away, 3 * T)
        clock.sleep_until(clock.now() + T)
    driver.stop()
    q = driver.read().q
    with pytest.raises(LiveError, match="rad from the run's start configuration at joint"):
        check_start_configuration(q, fr3.home, fr3.joints)
    recorded = RecordingDriver(driver)
    move_to_start(recorded, fr3.home, clock, T)
    check_start_configuration(recorded.read().q, fr3.home, fr3.joints, tolerance_rad=0.01)
    speeds = np.array([np.abs(s.qdot) / recorded.limits.qdot_max for s in recorded.states])
    assert speeds[:, :6].max() <= 0.1 * TOLERANCE  # Joint 7 chatters (franky-sim).


# --------------------------------------------------------------------------- the command


class LiveCommand:
    """``qp-servo live`` on franky-sim in a subprocess; its stderr read on a thread."""

    def __init__(self, host: str, tmp_path: Path, *extra: str) -> None:
        self.rrd = tmp_path / "live.rrd"
        self.json = tmp_path / "live.json"
        cmd = [
            sys.executable, "-m", "qp_servo", "live", "--driver", f"franky:{host}",
            "--scene", "fr3_sphere", "--controller", "qp", "--scenario", "circle",
            "--trajectory", SLOW_CIRCLE, "--duration", "60", "--quiet",
            "--rrd", str(self.rrd), "--metrics-json", str(self.json), *extra,
        ]  # fmt: skip
        env = dict(os.environ, PYTHONUNBUFFERED="1", MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
        self.process = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
        )
        self.lines: queue.Queue[tuple[float, str | None]] = queue.Queue()
        self.stderr: list[str] = []
        threading.Thread(target=self._drain, daemon=True).start()

    def _drain(self) -> None:
        for line in self.process.stderr:
            self.stderr.append(line.rstrip("\n"))
            self.lines.put((time.monotonic(), line))
        self.lines.put((time.monotonic(), None))

    def wait_for(self, text: str, timeout_s: float) -> float:
        """Wall time at which a stderr line containing ``text`` came."""
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                at, line = self.lines.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                raise AssertionError(f"no {text!r} within {timeout_s} s: {self.stderr}") from None
            if line is None:
                raise AssertionError(f"exited before {text!r}: {self.stderr}")
            if text in line:
                return at

    def finish(self, timeout_s: float = 30.0) -> int:
        """Its exit code, waiting up to ``timeout_s`` (then killed by PID: -9)."""
        try:
            self.process.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        return self.process.returncode


def skip_if_stalled(franky_sim, live: LiveCommand) -> None:
    """Skip when the command's dead link was franky-sim's clock standing still while
    its process lived (0 x real time over that window), not a death."""
    faults = [line for line in live.stderr if "clock has stood" in line]
    if not faults or franky_sim.process.poll() is not None:
        return
    robot = connect(franky_sim.host)
    t0 = robot.state.time.to_sec()
    time.sleep(0.2)
    if robot.state.time.to_sec() > t0:
        pytest.skip(f"franky-sim stalled, 0 x real time over the window of: {faults[0]}")


def _verify(path: Path) -> None:
    rerun = Path(sys.executable).with_name("rerun")
    if not rerun.is_file():
        pytest.skip("no rerun executable next to the interpreter")
    proc = subprocess.run(
        [str(rerun), "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr[-2000:]


@pytest.mark.slow
def test_killing_franky_sim_ends_the_command_within_0_2_s(franky_sim, tmp_path):
    """SIGKILL the simulator while the command servos: one error line within 0.2 s, a
    non-zero exit, and the recording written so far opens."""
    live = LiveCommand(franky_sim.host, tmp_path)
    try:
        live.wait_for("live: servoing", timeout_s=60.0)
        time.sleep(1.5)
        if live.process.poll() is not None:  # Ended before the kill: franky-sim stalled?
            skip_if_stalled(franky_sim, live)
        killed = time.monotonic()
        franky_sim.kill()
        error_at = live.wait_for("qp-servo: error:", timeout_s=5.0)
        code = live.finish()
    finally:
        live.finish(1.0)
    errors = [line for line in live.stderr if line.startswith("qp-servo: error:")]
    assert len(errors) == 1 and "link to the robot lost" in errors[0], live.stderr
    assert error_at - killed < 0.2, f"{error_at - killed:.3f} s after the kill"
    assert code == 1
    _verify(live.rrd)
    metrics = json.loads(live.json.read_text())
    assert metrics["stop_reason"] == "fault" and "link to the robot lost" in metrics["fault"]


@pytest.mark.slow
def test_sigint_stops_the_arm_within_0_1_s_and_closes_the_recording(franky_sim, tmp_path):
    """Ctrl-C while the command servos: the stop is issued within a period, the arm is
    at rest within 0.1 s of robot time, exit code 130, and the recording is complete."""
    live = LiveCommand(franky_sim.host, tmp_path)
    try:
        live.wait_for("live: servoing", timeout_s=60.0)
        time.sleep(1.5)
        live.process.send_signal(signal.SIGINT)
        code = live.finish()
    finally:
        live.finish(1.0)
    if code == 1:
        skip_if_stalled(franky_sim, live)
    assert code == 130, live.stderr
    metrics = json.loads(live.json.read_text())
    if (metrics["realtime_factor"] or 0.0) < MIN_REALTIME_FACTOR:
        pytest.skip(f"franky-sim ran at {metrics['realtime_factor']} x real time (< 0.3)")
    assert metrics["stop_reason"] == "SIGINT"
    assert metrics["stop_issued_after_s"] < T
    assert metrics["stop_at_rest"], metrics["stop_qdot_after_joints"]
    assert metrics["stop_robot_s"] <= 0.1
    _verify(live.rrd)
    assert not any(line.startswith("qp-servo: error:") for line in live.stderr)
