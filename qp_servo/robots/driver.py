r"""What a real (or remotely simulated) arm offers a law: the robot driver interface.

A :class:`RobotDriver` streams joint velocities to an arm that runs its own clock:

- :meth:`~RobotDriver.read` gives the measured state, stamped in the *robot's* time
  (not the client's wall clock: a simulator may run slower than real time);
- :meth:`~RobotDriver.send` commands :math:`\dot q` (rad/s, one entry per joint of
  :attr:`~RobotDriver.joint_names`), held for ``hold_s`` and then brought to rest by
  the robot itself: a hold of a few control periods is a dead-man switch, so a
  client that stops sending stops the arm;
- :meth:`~RobotDriver.poll`, called every control period, raises :class:`DriverError`
  for a fault that happened asynchronously (a motion the robot aborted, a dead link);
- :meth:`~RobotDriver.stop` brings the arm to rest now and never raises;
- :meth:`~RobotDriver.close` stops and disconnects.

Every driver refuses, before anything reaches the robot, a command that
:func:`check_command` rejects: wrong shape, non-finite, or over the velocity bound
:math:`|\dot q_i| > \dot q_{max,i}(1 + \epsilon)` of :attr:`~RobotDriver.limits`
(:math:`\epsilon` = :data:`~qp_servo.robots.limits.VELOCITY_TOLERANCE`, the tolerance of
:meth:`ArmLimits.velocity_violation`); within that tolerance the command is clipped
to the bound, so the robot never sees more than its bound.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ..exceptions import DriverError
from .limits import VELOCITY_TOLERANCE, ArmLimits

__all__ = ["VELOCITY_TOLERANCE", "DriverError", "RobotDriver", "RobotState", "check_command"]


@dataclass(frozen=True)
class RobotState:
    """The measured state of the arm.

    Attributes:
        q: Joint positions (n,), rad.
        qdot: Joint velocities (n,), rad/s.
        time_s: When the robot measured them, s, in the robot's own clock (its origin
            is the robot's; only differences between two states mean something).
    """

    q: np.ndarray
    qdot: np.ndarray
    time_s: float


@runtime_checkable
class RobotDriver(Protocol):
    """A joint-velocity interface to an arm (see the module docstring).

    Attributes:
        joint_names: The n joints, in command order.
        limits: Their position limits and the law's velocity bounds (rad, rad/s).
    """

    joint_names: tuple[str, ...]
    limits: ArmLimits

    def read(self) -> RobotState:
        """The latest measured state.

        Raises:
            DriverError: If the link to the robot is lost.
        """
        ...

    def send(self, qdot: np.ndarray, hold_s: float) -> None:
        """Command the joint velocities ``qdot`` (n,) rad/s, held for ``hold_s`` s;
        after that the robot stops by itself. A new command replaces the previous one.

        Raises:
            DriverError: The command was refused (shape, non-finite, over the bound,
                invalid hold) and nothing was sent; or the driver has faulted.
        """
        ...

    def poll(self) -> None:
        """Check for asynchronous faults; call it every control period.

        Raises:
            DriverError: With one line saying what happened.
        """
        ...

    def stop(self) -> None:
        """Bring the arm to rest now (best effort; never raises)."""
        ...

    def close(self) -> None:
        """Stop the arm and disconnect; the driver cannot be used afterwards."""
        ...


def check_command(qdot: np.ndarray, limits: ArmLimits) -> np.ndarray:
    r"""The command a driver may send, or :class:`DriverError`.

    Accepts :math:`|\dot q_i| \le \dot q_{max,i}(1 + \epsilon)` and returns it clipped
    to :math:`[-\dot q_{max}, \dot q_{max}]` (a change of at most
    :math:`\epsilon = 10^{-6}` relative).

    Args:
        qdot: Commanded joint velocities (n,), rad/s.
        limits: The bounds :attr:`ArmLimits.qdot_max` (n,), rad/s.

    Returns:
        A new float array (n,).

    Raises:
        DriverError: Wrong shape, a non-finite entry, or an entry over its bound.
    """
    command = np.array(qdot, dtype=float)
    if command.shape != (limits.size,):
        raise DriverError(f"refused: a command of shape {command.shape} for {limits.size} joints")
    if not np.all(np.isfinite(command)):
        bad = int(np.flatnonzero(~np.isfinite(command))[0])
        raise DriverError(f"refused: joint {bad + 1} velocity is {command[bad]} (not finite)")
    if limits.velocity_violation(command, tol=VELOCITY_TOLERANCE):
        ratio = np.abs(command) / limits.qdot_max
        worst = int(np.argmax(ratio))
        raise DriverError(
            f"refused: joint {worst + 1} velocity {command[worst]:.4g} rad/s is over its "
            f"bound {limits.qdot_max[worst]:.4g} rad/s ({ratio[worst]:.3g} x)"
        )
    return limits.clip_velocity(command)
