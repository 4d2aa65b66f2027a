"""The franky driver against franky-sim: streamed velocities, the dead-man hold,
refused commands, asynchronous faults, a killed simulator, stop().

Every assertion on motion is in the robot's own clock (``RobotState.time_s``, franky's
``state.time``): franky-sim is not lock-stepped to the test. The exception is the
kill-detection latency, measured in wall time because the robot's clock is what
stops. The loops pace their commands by the wall clock, as a real control loop does.
A test skips only when franky is not installed, or when franky-sim's measured
real-time factor is below 0.3 (tests/franky_sim_process.py).
"""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest
from franky_sim_process import franky, franky_sim_fixture, skip_if_slow  # noqa: F401

from qp_servo.robots import ArmLimits
from qp_servo.robots.driver import DriverError, RobotDriver, RobotState
from qp_servo.scene import load_scene

# Long, and on the wall clock (signals, franky-sim, real-time loops): CI runs these alone.
pytestmark = [pytest.mark.slow, pytest.mark.realtime]

PERIOD_S = 0.02  # the control period of the loops below (50 Hz)
HOLD_S = 0.06  # three periods: the dead-man hold
REST = 0.01  # rad/s: at rest (franky-sim's friction leaves ~0.003 rad/s)


def test_import_without_franky_tells_how_to_install_it():
    """In a fresh interpreter where ``import franky`` fails (a None entry in sys.modules
    is Python's own way to make an import raise ImportError), the driver module says how
    to install the extra, in one line."""
    code = (
        "import sys; sys.modules['franky'] = None\n"
        "from qp_servo.exceptions import DriverError\n"
        "try:\n"
        "    import qp_servo.live.franky_driver\n"
        "except DriverError as e:\n"
        "    print('REFUSED', e)\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.splitlines()
    assert len(lines) == 1 and lines[0].startswith("REFUSED"), proc.stdout
    assert "pip install 'qp_servo[franka]'" in lines[0]


@pytest.fixture
def limits() -> ArmLimits:
    """The FR3's law-side limits: fr3.xml's ranges and ctrlrange bounds."""
    return load_scene("fr3_sphere").kinematics().limits


@pytest.fixture
def driver(franky_sim, limits):
    from qp_servo.live.franky_driver import FrankyDriver

    robot = FrankyDriver(franky_sim.host, limits)
    try:
        skip_if_slow(robot.robot)
        yield robot
    finally:
        robot.close()


def stream(driver, qdot, robot_s: float, hold_s: float = HOLD_S, between=None):
    """Send ``qdot`` every period for ``robot_s`` of robot time, reading the state about
    every millisecond; ``between(k)`` runs before the k-th send. Returns the states."""
    states = [driver.read()]
    end = states[0].time_s + robot_s
    next_send, k = time.monotonic(), 0
    while states[-1].time_s < end:
        if time.monotonic() >= next_send:
            if between is not None:
                between(k)
            driver.send(qdot, hold_s)
            next_send += PERIOD_S
            k += 1
        driver.poll()
        states.append(driver.read())
        time.sleep(0.001)
    return states


def watch(driver, robot_s: float):
    """Poll and read about every millisecond for ``robot_s`` of robot time."""
    states = [driver.read()]
    end = states[0].time_s + robot_s
    while states[-1].time_s < end:
        driver.poll()
        states.append(driver.read())
        time.sleep(0.001)
    return states


def arrays(states):
    return (
        np.array([s.time_s for s in states]),
        np.array([s.q for s in states]),
        np.array([s.qdot for s in states]),
    )


def test_the_driver_is_a_robot_driver(driver, limits):
    assert isinstance(driver, RobotDriver)
    assert driver.joint_names == tuple(f"joint{i}" for i in range(1, 8))
    assert driver.limits is limits
    state = driver.read()
    assert isinstance(state, RobotState) and state.q.shape == state.qdot.shape == (7,)
    # franky's own guards were set: its velocity limit is the law's bound, its
    # acceleration and jerk the FR3's (tighter than franky's Panda defaults).
    np.testing.assert_array_equal(driver.robot.joint_velocity_limit.get(), limits.qdot_max)
    np.testing.assert_array_equal(driver.robot.joint_acceleration_limit.get(), [10, 7.5] + [10] * 5)
    np.testing.assert_array_equal(driver.robot.joint_jerk_limit.get(), [5000, 3750] + [5000] * 5)


def test_a_sent_velocity_moves_the_arm_at_that_velocity(driver):
    qdot = np.array([0.5, -0.3, 0.4, 0.4, -0.6, 0.5, 0.0])
    t, q, measured = arrays(stream(driver, qdot, robot_s=0.6))
    start = t[0]
    # Half the command within 70 ms of the first send (franky ramps at 7.5-10 rad/s^2).
    moving = np.flatnonzero(qdot)
    for j in moving:
        reached = t[np.argmax(measured[:, j] / qdot[j] >= 0.5)] - start
        assert reached < 0.07, f"joint {j + 1} reached half its command after {reached:.3f} s"
    # After 0.15 s: the position moves at the command (robot time) and so does qdot.
    steady = t >= start + 0.15
    span = t[steady][-1] - t[steady][0]
    assert span > 0.3
    rate = (q[steady][-1] - q[steady][0]) / span
    np.testing.assert_allclose(rate, qdot, rtol=0.03, atol=0.005)
    np.testing.assert_allclose(np.median(measured[steady], axis=0), qdot, rtol=0.03, atol=0.005)


def test_after_the_hold_the_arm_comes_to_rest_by_itself(driver):
    """One command, then nothing: the dead-man hold ends it and franky stops the arm
    within its acceleration limit, no later than ramp + hold + stop + 60 ms."""
    qdot = np.array([0.5, 0.0, 0.0, 0.0, -0.5, 0.0, 0.0])
    start = driver.read().time_s
    driver.send(qdot, HOLD_S)
    t, q, measured = arrays(watch(driver, robot_s=0.6))
    assert np.max(np.abs(measured[:, 0])) > 0.45, "it moved"
    ramp = np.max(np.abs(qdot) / driver.acceleration_limit)
    deadline = start + ramp + HOLD_S + ramp + 0.06
    after = t >= deadline
    assert after.sum() > 50
    assert np.max(np.abs(measured[after])) < REST
    assert np.max(np.abs(q[after][-1] - q[after][0])) < 2e-3, "and it stays there"


def test_refused_commands_never_reach_the_arm(driver, limits):
    """NaN, 10 x the bound, the wrong shape and a zero hold are refused while a valid
    stream at 0.9 x the bound runs: nothing faults, and no joint ever moves faster
    than its bound (at the full bound franky-sim peaks at 1.0004 x: 0.9 leaves room)."""
    qdot = np.zeros(7)
    qdot[[0, 4]] = 0.9 * limits.qdot_max[[0, 4]] * np.array([1.0, -1.0])
    refusals = []

    def try_bad(k: int) -> None:
        if k % 4 == 1:
            for bad, hold in (
                (np.full(7, np.nan), HOLD_S),
                (10.0 * limits.qdot_max, HOLD_S),
                (np.zeros(6), HOLD_S),
                (qdot, 0.0),
                (qdot, 10.0),
            ):
                with pytest.raises(DriverError, match="^refused") as info:
                    driver.send(bad, hold)
                refusals.append(str(info.value))

    t, q, measured = arrays(stream(driver, qdot, robot_s=0.5, between=try_bad))
    assert len(refusals) >= 10
    assert np.all(np.max(np.abs(measured), axis=0) <= limits.qdot_max)
    assert np.max(np.abs(measured[:, 0])) > 0.85 * limits.qdot_max[0], "the valid stream ran"
    driver.poll()  # nothing reached franky: no fault


def test_an_asynchronous_fault_is_one_driver_error_and_latches(driver, limits):
    """A motion franky aborts (here: over franky's velocity limit, which the driver set
    to the bound, sent around the driver's own check) surfaces at poll() as one line;
    then every send is refused and the arm has not moved."""
    q0 = driver.read().q
    bad = np.zeros(7)
    bad[0] = 2.0 * limits.qdot_max[0]
    driver.robot.move(
        franky.JointVelocityMotion(bad, duration=franky.Duration(60)), asynchronous=True
    )
    with pytest.raises(DriverError, match="^robot fault: ") as info:
        watch(driver, robot_s=0.2)
    assert "\n" not in str(info.value)
    assert "exceeds maximum velocity" in str(info.value)
    with pytest.raises(DriverError, match="faulted"):
        driver.send(np.zeros(7), HOLD_S)
    with pytest.raises(DriverError, match="robot fault"):
        driver.poll()
    assert np.max(np.abs(driver.read().q - q0)) < 1e-3
    driver.stop()  # never raises


def test_a_killed_simulator_is_detected_within_0_2_s(driver, franky_sim):
    """franky keeps accepting commands for ~1 s after franky-sim dies, and its state
    keeps returning the last packet: the driver sees the robot's clock stand still.
    Latency in wall time (the robot's clock is what stopped): under 0.2 s."""
    qdot = np.r_[0.3, np.zeros(6)]
    stream(driver, qdot, robot_s=0.2)
    franky_sim.kill()
    killed = time.monotonic()
    with pytest.raises(DriverError, match="link to the robot lost") as info:
        while time.monotonic() - killed < 2.0:
            driver.send(qdot, HOLD_S)
            driver.poll()
            driver.read()
            time.sleep(PERIOD_S)
    latency = time.monotonic() - killed
    assert latency < 0.2, f"detected after {latency:.3f} s"
    assert "\n" not in str(info.value)
    # Afterwards nothing blocks on the dead link (franky's calls would take ~1 s each),
    # except close(): releasing franky's robot waits for libfranka's timeout.
    begin = time.monotonic()
    for call in (driver.read, driver.poll, lambda: driver.send(qdot, HOLD_S)):
        with pytest.raises(DriverError):
            call()
    driver.stop()
    assert time.monotonic() - begin < 0.05
    begin = time.monotonic()
    driver.close()
    assert time.monotonic() - begin < 1.5


def test_stop_brings_the_arm_to_rest(driver):
    """Streaming at 0.8 rad/s with a long hold (it would not stop by itself for 0.2 s),
    stop() brings it to rest within its acceleration limit and returns when it is
    there; the driver is still usable afterwards."""
    qdot = np.r_[0.8, np.zeros(6)]
    stream(driver, qdot, robot_s=0.3, hold_s=0.2)
    before = driver.read()
    assert before.qdot[0] > 0.75
    driver.stop()
    after = driver.read()
    braking = 0.8 / driver.acceleration_limit[0]
    assert after.time_s - before.time_s < braking + 0.06
    assert np.max(np.abs(after.qdot)) < 2 * REST
    t, q, measured = arrays(watch(driver, robot_s=0.2))
    assert np.max(np.abs(measured[t > after.time_s + 0.05])) < REST
    driver.poll()  # stopping is not a fault
    driver.stop()  # at rest: still fine
    driver.send(np.zeros(7), HOLD_S)


def test_bounds_franky_cannot_take_are_refused_at_connection(franky_sim, limits):
    """The FR3's published velocities exceed franky's limits (the Panda's), which
    cannot be raised: a driver with those bounds is refused."""
    from qp_servo.live.franky_driver import FrankyDriver

    published = ArmLimits(limits.q_min, limits.q_max, np.array([2.62] * 4 + [5.26, 4.18, 5.26]))
    with pytest.raises(DriverError, match="cannot be raised"):
        FrankyDriver(franky_sim.host, published)
    with pytest.raises(DriverError, match="acceleration limit"):
        FrankyDriver(franky_sim.host, limits, acceleration_limit=np.full(7, 30.0))
    with pytest.raises(DriverError, match="7 joints"):
        FrankyDriver(franky_sim.host, ArmLimits(np.zeros(6), np.ones(6), np.ones(6)))


def test_no_robot_at_the_address_is_one_driver_error():
    pytest.importorskip("franky")
    from qp_servo.live.franky_driver import FrankyDriver

    limits = load_scene("fr3_sphere").kinematics().limits
    with pytest.raises(DriverError, match="cannot connect to the robot at 127.0.0.254"):
        FrankyDriver("127.0.0.254", limits)
