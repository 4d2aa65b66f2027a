"""The wall-clock loop on the simulated driver with a manual clock: what it does each
period, checked exactly (time moves only when the loop sleeps or a test double spends
it, so every run is the same).

The oracle of the first test is the simulated loop itself: with a manual clock and a
triggered rendered eye, a live run is the simulated run, record for record. The others
give the loop a slow camera (late periods), a frozen camera, a lost target, a law that
returns NaN or 10 x its bound, a dry run, a stop request, a faulting driver and a far
start pose.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import signal
import threading

import numpy as np
import pytest
from live_parts import (
    REST,
    FaultyDriver,
    FreezingCamera,
    RecordingDriver,
    SlowCamera,
    build_loop,
    nan_or_ten_times,
    rendered_eye,
    sabotaged_factory,
    same,
)

from qp_servo.camera import CameraIntrinsics
from qp_servo.exceptions import DriverError, LiveError, LoopFault
from qp_servo.laws.base import Observation
from qp_servo.laws.presets import make_factory
from qp_servo.live.clock import ManualClock, WallClock
from qp_servo.live.joint_history import JointHistory
from qp_servo.live.safety import REST_CAMERA, REST_LOST, Safety, Watchdog
from qp_servo.live.settings import LiveSettings
from qp_servo.live.simulated_driver import SimulatedDriver
from qp_servo.live.start_configuration import check_start_configuration, move_to_start
from qp_servo.live.stop import StopRequest, exit_code, stop_on_signals
from qp_servo.loop.simulated_loop import SimulatedLoop
from qp_servo.robots.rest_ramp import rest_step
from qp_servo.scenario import load_scenario
from qp_servo.scene import load_scene

RATE = 50.0
T = 1.0 / RATE


@pytest.fixture(scope="module")
def puma():
    return load_scene("sphere_tracking")


@pytest.fixture
def clock():
    return ManualClock(100.0)  # Any origin: only differences mean something.


def sim_driver(scene, clock, **kwargs):
    return RecordingDriver(SimulatedDriver(scene, clock=clock, **kwargs))


def run_loop(loop, camera, **kwargs):
    try:
        return loop.run(**kwargs)
    finally:
        camera.close()


def modes(result):
    return [p.mode for p in result.periods]


# --------------------------------------------------------------------------- the oracle


def kept(records: list):
    """An observer keeping each record, its image as a digest."""

    def keep(record) -> None:
        digest = hashlib.sha256(np.ascontiguousarray(record.image)).hexdigest()
        records.append(dataclasses.replace(record, image=digest))

    return keep


@pytest.mark.parametrize(
    ("controller", "scenario", "scene"),
    [("qp", "circle", "sphere_tracking"), ("qp-marker", "marker_rotation_180", "marker_tracking")],
)
def test_with_a_manual_clock_the_live_loop_gives_the_simulated_loops_records(
    controller, scenario, scene
):
    """Frame at the deadline, command from it, physics over the period: the simulated
    loop's step. Every record is the same, field by field and bit for bit: the image,
    the detection the law was given, the command and the law's diagnostics, the truth,
    both times (a clock from 0, so that the loop's times are the simulated loop's to
    the last bit; a stopwatch that stands, so that the law's time is 0 in both)."""
    clock, stopwatch = ManualClock(0.0), lambda: 0.0
    sc = load_scenario(scenario).with_overrides(duration_s=1.5)
    arm = load_scene(scene)
    driver = sim_driver(arm, clock)
    live_records, simulated_records = [], []
    loop, eye = build_loop(arm, driver, clock, scenario=sc, controller=controller,
                           stopwatch=stopwatch)  # fmt: skip
    live = run_loop(loop, eye, observers=[kept(live_records)], keep_images=True)
    with SimulatedLoop(sc, make_factory(controller), arm, stopwatch=stopwatch) as simulated:
        simulated.run(observers=[kept(simulated_records)], keep_images=True)
    assert len(live_records) == len(simulated_records) == 75
    for live_record, simulated_record in zip(live_records, simulated_records, strict=True):
        same(live_record, simulated_record, f"step {simulated_record.step}")
    assert all(r.diagnostics is not None for r in live_records), "the QP's internals"
    assert live.metrics["late_periods"] == 0 and live.metrics["latency_ms_p50"] == 0.0
    assert live.metrics["robot_time_s"] == pytest.approx(1.5 - T, abs=1e-9)  # The clock's.


# --------------------------------------------------------------------------- timing


def test_periods_run_on_absolute_deadlines_and_late_ones_are_counted(puma, clock):
    """Every 10th capture costs 1.5 T (periods 8, 18, ...: the first capture is the
    wait for the first frame): that period sends late, the next starts at once (late,
    not made up) and sends within its own period; every other period starts exactly on
    its deadline t0 + kT. A capture of 2.5 T also skips the next deadline."""
    driver = sim_driver(puma, clock)
    loop, cam = build_loop(
        puma, driver, clock, duration_s=1.0, wrap=lambda eye: SlowCamera(eye, clock, 1.5 * T, 10)
    )
    result = run_loop(loop, cam)
    periods = result.periods
    assert [p.step for p in periods] == list(range(50))
    slow = [8, 18, 28, 38, 48]
    assert [p.step for p in periods if p.late] == slow
    assert result.metrics["late_periods"] == 5 and result.metrics["skipped_periods"] == 0
    for p in periods:
        if p.step - 1 in slow:  # Right after a slow one: started late.
            assert p.start_s == pytest.approx((p.step + 0.5) * T)
        else:
            assert p.start_s == pytest.approx(p.step * T, abs=1e-9)

    clock = ManualClock()
    driver = sim_driver(puma, clock)
    loop, cam = build_loop(
        puma, driver, clock, duration_s=1.0, wrap=lambda eye: SlowCamera(eye, clock, 2.5 * T, 10)
    )
    result = run_loop(loop, cam)
    steps = [p.step for p in result.periods]
    late = [p.step for p in result.periods if p.late]
    assert late[:2] == [8, 19]  # Deadline 9 skipped: the 10th capture after 8 is at 19.
    for k in late:  # Each one skipped the next deadline; the one after started at once.
        assert k + 1 not in steps and (k + 2 in steps or k + 2 >= 50)
        assert all(p.skipped == (1 if p.step in late else 0) for p in result.periods)
    assert result.metrics["skipped_periods"] == len(late) == 4
    assert result.metrics["late_periods"] == 2 * len(late)


def test_the_progress_and_the_summary_count_the_same_periods(puma, clock):
    """A 2.5 T capture every 10th period skips the next deadline. The progress ends at
    the run's 42 periods, and so do the periods run plus the skipped ones, which the
    summary names; the last period's overrun past the run's end skips nothing."""
    from qp_servo.live.period_metrics import period_counts

    driver = sim_driver(puma, clock)
    loop, cam = build_loop(
        puma, driver, clock, duration_s=42 * T,
        wrap=lambda eye: SlowCamera(eye, clock, 2.5 * T, 10),
    )  # fmt: skip
    calls: list[tuple[int, int]] = []
    result = run_loop(loop, cam, progress=lambda k, n: calls.append((k, n)))
    m = result.metrics
    assert [p.step for p in result.periods if p.late] == [8, 19, 30, 41]  # 41: the last.
    assert calls[-1] == (42, 42)
    assert (m["steps"], m["skipped_periods"]) == (39, 3)
    assert period_counts(m, RATE, 42) == (
        "42 periods at 50 Hz (39 run; 3 skipped, the loop still busy at their deadline), 7 late"
    )
    assert period_counts(m | {"skipped_periods": 0, "late_periods": 4}, RATE, 39) == (
        "39 periods at 50 Hz, 4 late"
    )


def test_latency_is_from_the_frames_capture_to_the_command(puma, clock):
    """Each capture costs 4 ms after the frame's stamp; nothing else takes time."""
    driver = sim_driver(puma, clock)
    loop, cam = build_loop(
        puma, driver, clock, duration_s=0.5, wrap=lambda eye: SlowCamera(eye, clock, 0.004, 1)
    )
    metrics = run_loop(loop, cam).metrics
    assert metrics["latency_ms_p50"] == pytest.approx(4.0)
    assert metrics["latency_ms_p99"] == pytest.approx(4.0)
    assert metrics["late_periods"] == 0


# --------------------------------------------------------------------------- safety


def test_a_frozen_camera_brings_the_arm_to_rest_within_half_a_second(puma, clock):
    """After 40 frames (the first is the wait for it, then one a period) the camera
    freezes: 3 periods after its last new frame the rest ramp starts, and the arm is at
    rest well within 0.5 s of robot time."""
    driver = sim_driver(puma, clock)
    loop, cam = build_loop(
        puma, driver, clock, duration_s=2.0, wrap=lambda eye: FreezingCamera(eye, 40, clock)
    )
    result = run_loop(loop, cam)
    last_new = max(p.step for p in result.periods if p.new_frame)
    assert last_new == 38
    for p in result.periods:
        expected = "rest" if p.step >= last_new + 3 else "servo"
        assert p.mode == expected, p
    t_freeze = result.periods[last_new].robot_time_s
    moving = [s for s in driver.states if s.time_s <= t_freeze]
    assert np.max(np.abs(moving[-1].qdot)) > 0.05, "it was tracking"
    after = [s for s in driver.states if s.time_s >= t_freeze + 0.5]
    assert len(after) > 20
    assert max(np.max(np.abs(s.qdot)) for s in after) < REST
    assert any("no new camera frame" in e for e in result.events)


def test_a_target_lost_longer_than_the_timeout_rests_the_arm(puma, clock):
    """The detector sees nothing from 0.6 s on: the law coasts for the 0.5 s timeout,
    then the rest ramp; the arm is at rest 0.5 s after that."""
    detector = puma.target.detector()

    def blind(image):
        return None if clock.now() - start > 0.6 else detector(image)

    blind.reset = detector.reset
    start = clock.now()
    driver = sim_driver(puma, clock)
    loop, cam = build_loop(puma, driver, clock, duration_s=2.5, detector=blind)
    result = run_loop(loop, cam)
    rested = [p.step for p in result.periods if p.mode == "rest"]
    assert rested and rested[0] * T == pytest.approx(0.6 + 0.5, abs=2 * T)
    after = [s for s in driver.states if s.time_s - driver.states[0].time_s > 1.1 + 0.5]
    assert max(np.max(np.abs(s.qdot)) for s in after) < REST
    assert any("target lost" in e for e in result.events)


def test_nan_and_ten_times_the_bound_are_never_sent(puma, clock):
    """Two periods in three the law says NaN or 10 x the bound: none of it leaves, the
    rest ramp goes instead, and the arm never moves faster than its bound."""
    laws = []
    driver = sim_driver(puma, clock)
    factory = sabotaged_factory("qp", nan_or_ten_times, laws)
    loop, cam = build_loop(puma, driver, clock, duration_s=1.0, factory=factory)
    result = run_loop(loop, cam)
    bound = driver.limits.qdot_max
    sent = np.array(driver.sent)
    assert np.all(np.isfinite(sent)) and np.all(np.abs(sent) <= bound)
    measured = np.array([s.qdot for s in driver.states])
    assert np.all(np.abs(measured) <= bound * 1.02)
    assert result.metrics["refused_commands"] == laws[0].sabotaged == 33
    assert result.metrics["velocity_limit_violations"] == 0
    assert modes(result).count("servo") == 50 - 33
    assert any("not finite" in e for e in result.events)
    assert any("over its bound" in e for e in result.events)


def test_a_dry_run_commands_zero_and_records_the_laws_commands(puma, clock):
    driver = sim_driver(puma, clock)
    loop, cam = build_loop(puma, driver, clock, duration_s=0.5, dry_run=True)
    q0 = driver.read().q
    result = run_loop(loop, cam)
    assert all(np.all(s == 0.0) for s in driver.sent)
    assert np.max(np.abs(driver.read().q - q0)) < 1e-6
    assert result.metrics["jitter_rad_s2"] > 0.0, "the law's commands are recorded"
    assert result.metrics["dry_run"] is True


def test_a_stop_request_stops_the_arm_within_the_period(puma, clock):
    """A stop requested during period 20's work (a signal's handler sets the same
    request): its command is not sent, no period 21 starts, and the arm is stopped
    and at rest."""
    stop = StopRequest()
    driver = sim_driver(puma, clock)
    sends_then = []

    class Stopper(SlowCamera):
        def latest(self):
            if len(driver.sent) == 20 and not stop.is_set():
                stop.set("SIGINT", 2)
                sends_then.append(len(driver.sent))
            return super().latest()

    loop, cam = build_loop(
        puma, driver, clock, duration_s=2.0, wrap=lambda eye: Stopper(eye, clock, 0.0, 1)
    )
    result = run_loop(loop, cam, stop=stop)
    assert sends_then == [20]
    assert len(result.periods) == 20 and len(driver.sent) == 20
    assert driver.stops == 1
    report = result.stop
    assert report.reason == "SIGINT" and result.metrics["stop_reason"] == "SIGINT"
    assert report.issued_s == pytest.approx(20 * T)  # In the period it was asked in.
    assert report.qdot_after < REST
    assert report.robot_stop_s < 0.1


def test_a_driver_fault_ends_the_run_with_one_line_and_the_run_so_far(puma, clock):
    driver = FaultyDriver(SimulatedDriver(puma, clock=clock), after=25)
    loop, cam = build_loop(puma, driver, clock, duration_s=2.0)
    with pytest.raises(LoopFault) as info:
        run_loop(loop, cam)
    assert str(info.value) == "robot: robot fault: the test's reflex"
    assert len(info.value.result.periods) == 24
    assert info.value.result.metrics["stop_reason"] == "fault"
    assert driver.stops == 1


def test_the_loop_refuses_parts_that_do_not_fit(puma, clock):
    with pytest.raises(LiveError, match="rate_hz must be a positive number"):
        LiveSettings(rate_hz=0.0)
    fr3 = load_scene("fr3_sphere")
    driver = SimulatedDriver(fr3, clock=clock)
    with pytest.raises(LiveError, match="are not scene sphere_tracking's controlled joints"):
        build_loop(puma, driver, clock, duration_s=0.5)
    driver = SimulatedDriver(puma, clock=clock, max_hold_s=0.05)
    with pytest.raises(LiveError, match="longer than the driver accepts"):
        build_loop(puma, driver, clock, duration_s=0.5)


# --------------------------------------------------------------------------- start pose


def test_a_far_start_pose_is_refused_and_move_to_start_goes_there_slowly(puma, clock):
    far = puma.home + np.array([0.3, -0.2, 0.0, 0.0, 0.25, 0.0])
    driver = sim_driver(puma, clock, q0=far)
    at_j1 = r"0\.300 rad from the run's start configuration at j1"
    with pytest.raises(LiveError, match=at_j1) as info:
        check_start_configuration(driver.read().q, puma.home, puma.joints)
    assert "--move-to-start" in str(info.value) and "\n" not in str(info.value)
    check_start_configuration(puma.home + 0.01, puma.home, puma.joints)  # Within 0.05 rad.
    start = clock.now()
    took = move_to_start(driver, puma.home, clock, T)
    assert 0.0 < took <= clock.now() - start  # Robot time; then the stop settles it.
    check_start_configuration(driver.read().q, puma.home, puma.joints, tolerance_rad=0.006)
    speeds = np.array([np.abs(s.qdot) / driver.limits.qdot_max for s in driver.states])
    assert speeds.max() <= 0.1 * 1.05, "at most 10 % of each bound"
    assert took > 0.3 / (0.1 * driver.limits.qdot_max[0])


# --------------------------------------------------------------------------- pieces


def test_the_rest_ramp_brings_each_joint_to_rest_at_its_own_deceleration():
    a = np.array([2.0, 4.0, 1.0])
    v = np.array([1.0, -1.0, 0.2])  # At rest after 0.5, 0.25 and 0.2 s: 25, 13, 10 periods.
    ramp = [v]
    while np.any(ramp[-1]):
        ramp.append(rest_step(ramp[-1], a, T))
    ramp = np.array(ramp)
    assert len(ramp) - 1 == 25  # ceil(max_i |v_i| / (a_i T)) periods.
    assert np.all(ramp * v >= 0.0), "no joint goes past zero"
    assert np.all(np.abs(np.diff(ramp, axis=0)) <= a * T * (1 + 1e-12))
    for i, periods in enumerate((25, 13, 10)):
        expected = np.maximum(abs(v[i]) - a[i] * T * np.arange(len(ramp)), 0.0)
        np.testing.assert_allclose(np.abs(ramp[:, i]), expected, atol=1e-12)
        assert np.all(np.abs(ramp[periods + 1 :, i]) == 0.0)


def test_the_qp_laws_deceleration_is_the_live_loops_rest_ramp(puma):
    """One rest ramp: from the same command, the QP law decelerating on a lost target
    and the wall-clock loop resting the arm at the law's acceleration bound (20 rad/s^2
    on the Puma) command the same velocities, bit for bit, until both are at rest."""
    kinematics = puma.kinematics()
    intrinsics = CameraIntrinsics.from_model(puma.model, puma.camera, 640, 480)
    law = make_factory("qp")(kinematics, intrinsics, puma.target, T)
    start = kinematics.limits.qdot_max * np.array([0.8, -0.8, 0.4, -0.24, 0.8, 0.16])
    law.reset(previous=start)
    safety = Safety(kinematics.limits, np.full(6, 20.0), T, Watchdog())
    safety.sent(start)
    for k in range(100):
        lost = law.compute(Observation(k * T, puma.home, np.zeros(6), None))
        rest, mode = safety.command(lost.qdot, REST_CAMERA, k * T)
        safety.sent(rest)
        assert lost.status == "lost" and mode == "rest"
        assert np.array_equal(lost.qdot, rest), k
    assert not np.any(rest), "at rest"


def test_the_watchdog_rests_on_stale_frames_and_a_lost_target():
    dog = Watchdog(stale_periods=3, lost_timeout_s=0.5)
    dog.reset(0, 0.0)
    assert dog.update(0, True, 0.0, True) is None
    assert [dog.update(k, False, 0.0, False) for k in (1, 2, 3)] == [None, None, REST_CAMERA]
    assert dog.update(4, True, 0.08, False) is None
    assert dog.update(5, True, 0.50, False) is None
    assert dog.update(6, True, 0.52, False) == REST_LOST
    assert dog.update(7, True, 0.54, True) is None


def test_joint_history_interpolates_between_readings():
    history = JointHistory(length=3)
    assert history.at(0.0) is None
    for t, q in ((1.0, [0.0, 1.0]), (2.0, [1.0, 3.0]), (3.0, [2.0, 3.0]), (4.0, [4.0, 0.0])):
        history.add(t, np.array(q))
    np.testing.assert_allclose(history.at(2.25), [1.25, 3.0])
    np.testing.assert_allclose(history.at(3.5), [3.0, 1.5])
    np.testing.assert_allclose(history.at(1.0), [1.0, 3.0])  # Before the kept span.
    np.testing.assert_allclose(history.at(9.0), [4.0, 0.0])


def test_the_simulated_driver_holds_then_brings_the_arm_to_rest(puma, clock):
    """One command, held 60 ms: the arm follows it, then stops within the scene's
    deceleration after the hold; refused commands change nothing."""
    driver = SimulatedDriver(puma, clock=clock, stop_deceleration=4.0)
    t0 = driver.read().time_s
    qdot = np.zeros(6)
    qdot[0] = 0.4
    driver.send(qdot, 0.06)
    states = []
    for _ in range(200):
        clock.advance(0.002)
        states.append(driver.read())
    assert states[-1].time_s - t0 == pytest.approx(0.4, abs=1e-9), "robot time is the clock's"
    v = np.array([s.qdot[0] for s in states])
    t = np.array([s.time_s - t0 for s in states])
    assert v[t <= 0.06].max() > 0.3
    assert np.all(np.abs(v[t > 0.06 + 0.1 + 0.05]) < REST)  # tau = 0.4 / 4 = 0.1 s.
    with pytest.raises(DriverError, match="not finite"):
        driver.send(np.full(6, np.nan), 0.06)
    with pytest.raises(DriverError, match="over its bound"):
        driver.send(10.0 * driver.limits.qdot_max, 0.06)
    clock.advance(0.1)
    assert np.max(np.abs(driver.read().qdot)) < REST
    driver.close()
    with pytest.raises(DriverError, match="closed"):
        driver.read()


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_sets_the_stop_request_and_wakes_the_sleeping_loop(signum, code):
    """The handler only sets the request (no lock: safe wherever the main thread was);
    the loop's sleep wakes at once, and the old handler is back afterwards."""
    clock = WallClock()
    before = signal.getsignal(signum)
    with StopRequest() as stop, stop_on_signals(stop):
        timer = threading.Timer(0.1, os.kill, (os.getpid(), signum))
        start = clock.now()
        timer.start()
        woke = clock.sleep_until(start + 5.0, stop)
        waited = clock.now() - start
        timer.join()
    assert not woke and stop.reason == signal.Signals(signum).name
    assert exit_code(stop) == code
    assert 0.1 <= waited < 0.2
    assert stop.wall_s - start == pytest.approx(0.1, abs=0.05)
    assert signal.getsignal(signum) is before


def test_a_free_running_rendered_eye_renders_on_its_own_thread(puma):
    """At 20 fps on the wall clock: new frames 50 ms apart (later when a render on a
    loaded machine takes longer; never sooner), each drawn at the joints the driver
    measured; close() joins the render thread."""
    clock = WallClock()
    driver = SimulatedDriver(puma, clock=clock)
    eye = rendered_eye(puma, load_scenario("circle"), driver, clock, fps=20.0)
    try:
        assert eye.rendering_thread_alive
        eye.start(clock.now())
        frames = {}
        end = clock.now() + 0.8
        while clock.now() < end:
            frame = eye.latest()
            if frame is not None:
                frames[frame.index] = frame
            clock.sleep_until(clock.now() + 0.002)
    finally:
        eye.close()
    assert not eye.rendering_thread_alive
    assert len(frames) >= 6 and sorted(frames) == list(range(len(frames)))
    stamps = np.array([frames[i].time_s for i in sorted(frames)])
    assert 0.045 <= np.median(np.diff(stamps)) <= 0.1
    np.testing.assert_allclose(frames[0].q, puma.home, atol=1e-3)
    assert frames[0].truth is not None and frames[0].image.shape == (480, 640, 3)
