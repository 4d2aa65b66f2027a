"""The franky driver's dead-link watch, on a stand-in robot and a manual wall clock (no
franky-sim, no wall time): a dead link is the robot's clock standing still for a time,
whatever the control rate."""

import numpy as np
import pytest

pytest.importorskip("franky")

from qp_servo.exceptions import DriverError  # noqa: E402
from qp_servo.live.clock import ManualClock  # noqa: E402
from qp_servo.live.franky_driver import DEAD_LINK_S, FrankyDriver  # noqa: E402
from qp_servo.robots.limits import ArmLimits  # noqa: E402


class _Limit:
    def __init__(self, maximum):
        self.max = np.asarray(maximum, dtype=float)

    def set(self, value):
        pass


class _Time:
    def __init__(self, seconds):
        self.seconds = seconds

    def to_sec(self):
        return self.seconds


class _State:
    def __init__(self, seconds):
        self.q, self.dq, self.time = np.zeros(7), np.zeros(7), _Time(seconds)


class StandInRobot:
    """What the driver reads of a ``franky.Robot``: its limits and its state, whose
    clock stands at ``time_s`` until a test moves it."""

    is_in_control = False

    def __init__(self):
        self.joint_velocity_limit = _Limit(np.full(7, 2.6))
        self.joint_acceleration_limit = _Limit(np.full(7, 15.0))
        self.joint_jerk_limit = _Limit(np.full(7, 7500.0))
        self.time_s = 0.0

    @property
    def state(self):
        return _State(self.time_s)

    def move(self, motion, asynchronous=False, cutoff_frequency=None):
        pass

    def join_motion(self, timeout=None):
        pass


LIMITS = ArmLimits(np.full(7, -2.0), np.full(7, 2.0), np.ones(7))


def _driver(wall: ManualClock, robot: StandInRobot) -> FrankyDriver:
    return FrankyDriver("stand-in", LIMITS, robot=robot, wall_clock=wall.now)


@pytest.mark.parametrize("rate_hz", [1000.0, 50.0])
def test_a_stall_of_tens_of_milliseconds_is_no_dead_link_at_any_rate(rate_hz):
    """franky-sim below real time stands for tens of ms; at 1 kHz the driver took a
    4 ms stand (over three 1 ms periods) for a dead link: the probe's "clock has stood
    ... for 4 ms" after 2 periods."""
    wall, robot = ManualClock(), StandInRobot()
    driver = _driver(wall, robot)
    driver.read()
    for _ in range(int(0.04 * rate_hz)):  # 40 ms, read every period, the clock standing.
        wall.advance(1.0 / rate_hz)
        driver.read()
    robot.time_s += 0.001
    driver.read()
    driver.close()


def test_a_clock_that_stands_longer_than_the_dead_link_time_is_a_dead_link():
    wall, robot = ManualClock(), StandInRobot()
    driver = _driver(wall, robot)
    driver.read()
    wall.advance(0.9 * DEAD_LINK_S)
    driver.read()
    wall.advance(0.2 * DEAD_LINK_S)
    with pytest.raises(DriverError, match="clock has stood at 0.000 s for"):
        driver.read()
    with pytest.raises(DriverError):  # Latched.
        driver.poll()
    driver.close()
