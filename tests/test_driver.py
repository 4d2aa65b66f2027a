"""The robot driver interface: the command check every driver applies before sending."""

import numpy as np
import pytest

from qp_servo.exceptions import QpServoError
from qp_servo.robots import ArmLimits
from qp_servo.robots.driver import (
    VELOCITY_TOLERANCE,
    DriverError,
    RobotState,
    check_command,
)

BOUND = np.array([1.0875, 1.0875, 1.0875, 1.0875, 1.305, 1.305, 1.305])
LIMITS = ArmLimits(np.full(7, -2.0), np.full(7, 2.0), BOUND)


def test_a_command_within_its_bounds_passes_unchanged():
    command = np.linspace(-1.0, 1.0, 7)
    out = check_command(command, LIMITS)
    np.testing.assert_array_equal(out, command)
    assert out is not command
    np.testing.assert_array_equal(check_command(BOUND, LIMITS), BOUND)
    np.testing.assert_array_equal(check_command(-BOUND, LIMITS), -BOUND)


def test_round_off_over_the_bound_is_clipped_to_it():
    """|qdot| <= bound (1 + 1e-6) (ArmLimits.velocity_violation's tolerance) passes,
    clipped, so the robot never sees more than its bound."""
    command = BOUND * (1.0 + 0.5 * VELOCITY_TOLERANCE)
    np.testing.assert_array_equal(check_command(command, LIMITS), BOUND)
    np.testing.assert_array_equal(check_command(-command, LIMITS), -BOUND)


@pytest.mark.parametrize(
    "command, words",
    [
        (np.full(7, np.nan), "joint 1 velocity is nan"),
        (np.r_[np.zeros(6), np.inf], "joint 7 velocity is inf"),
        (10.0 * BOUND, "over its bound"),
        (np.r_[np.zeros(4), -1.306, 0.0, 0.0], "joint 5 velocity -1.306"),
        (BOUND * (1.0 + 2.0 * VELOCITY_TOLERANCE), "over its bound"),
        (np.zeros(6), "shape (6,) for 7 joints"),
        (np.zeros((7, 1)), "shape (7, 1)"),
    ],
)
def test_bad_commands_are_refused_with_one_line(command, words):
    with pytest.raises(DriverError, match="^refused: ") as info:
        check_command(command, LIMITS)
    assert words in str(info.value)
    assert "\n" not in str(info.value)


def test_driver_error_is_a_qp_servo_error():
    assert issubclass(DriverError, QpServoError)


def test_robot_state_is_frozen():
    state = RobotState(q=np.zeros(7), qdot=np.zeros(7), time_s=1.5)
    with pytest.raises(AttributeError):
        state.time_s = 2.0  # type: ignore[misc]
