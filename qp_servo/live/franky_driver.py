r"""A Franka arm (FR3 or Panda, real or franky-sim) as a
:class:`~qp_servo.robots.driver.RobotDriver`, through franky (franky-control 2.0.0).

Commands. :meth:`FrankyDriver.send` starts
``JointVelocityMotion(qdot, duration=Duration(hold ms))`` asynchronously; each new
motion preempts the previous one. franky's motion generator reaches :math:`\dot q`
within its joint acceleration and jerk limits, holds it for ``hold_s``, then stops
smoothly: a hold of a few control periods is the dead-man switch. franky checks every
target against its joint velocity limit, which this driver sets to the law's bounds
(a second guard behind :func:`~qp_servo.robots.driver.check_command`).

Limits. franky's limits are the Panda's and cannot be raised (velocity
(2.175 x4, 2.61 x3) rad/s, acceleration (15, 7.5, 10, 12.5, 15, 20, 20) rad/s^2,
jerk (7500, 3750, 5000, 6250, 7500, 10000, 10000) rad/s^3); the FR3's published
acceleration and jerk (10 rad/s^2, 5000 rad/s^3 each) are lower on joints 1 and 4-7,
equal on joint 3 and higher on joint 2. The
constructor, while the robot is not in control (franky refuses to change limits
during a motion), sets franky's acceleration and jerk limits to the tighter of the
two (or to the given ones) and its velocity limit to ``limits.qdot_max``, which must
not exceed franky's.

Faults. An over-limit or non-finite target of an asynchronous motion does not raise
in ``move()``: the motion aborts and the error surfaces at the next
``poll_motion()``, which :meth:`FrankyDriver.poll` calls and turns into a
:class:`~qp_servo.exceptions.DriverError` of one line. A dead link does not raise for about a
second (libfranka's UDP timeout) while ``state`` keeps returning the last cached
state: the driver declares the link dead when the robot's clock (``state.time``) has
not advanced for :data:`DEAD_LINK_S` of wall time, whatever the control rate (the
robot's clock is what stopped, so this one check uses the wall clock). With no motion
running, reading the state is a blocking request, and a dead link surfaces only at
libfranka's timeout (~1 s). Any fault latches: the driver refuses further commands;
connect a new one.

Pitfalls handled here: ``Duration(0)`` never moves (a hold under 1 ms is refused);
``robot.stop()`` is abrupt (~70 rad/s^2 on franky-sim, and the next ``poll_motion()``
raises "Move command preempted"), so :meth:`FrankyDriver.stop` uses a
``JointVelocityStopMotion`` first; for the 4-7 ms after a motion starts from rest,
``state`` is the last one read before it, however old (measured: 0.35 s old after an
idle half second without reads), so that start gets a grace period until the
robot's clock moves (at most :data:`START_GRACE_S`).
Not handled (cannot be, from the client): the hold runs in franky's control thread
inside this process, so it stops the arm when the Python loop stalls, but not when
the whole process is frozen; then a real robot stops with libfranka's
communication_constraints_violation reflex, franky-sim (no watchdog) keeps the last
velocity.

Measured on franky-sim 1.0.4 (2 shared cores, real-time factor 0.95): ``send``
0.25 ms median (p99 0.41 ms), ``read`` 0.03 ms (p99 0.06 ms) while a motion runs and
~1 ms when none does; the measured velocity follows a smooth command 4-7 ms late
with gain 0.995; a step from rest moves after ~10 ms and reaches 50 % of 0.3 rad/s at
24 ms (franky's ramp at 10 rad/s^2); a killed simulator is detected once its clock
has stood for ``dead_link_s`` (with 60 ms: 61 ms after the kill, polled every
millisecond);
:meth:`FrankyDriver.close` on the dead link then takes ~0.93 s (franky disconnecting).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence

import numpy as np

from ..exceptions import DriverError
from ..robots.driver import RobotState, check_command
from ..robots.limits import ArmLimits

# franky is optional: imported here, never by qp_servo.robots, so qp_servo runs without it.
try:
    import franky
except ImportError as _missing:
    raise DriverError(
        f"the franky driver needs franky ({_missing}): pip install 'qp_servo[franka]'"
    ) from None

#: The arm's joints, in command order (the names of scenes/fr3.xml and panda.xml).
JOINT_NAMES = tuple(f"joint{i}" for i in range(1, 8))
#: FR3 joint acceleration limit, rad/s^2 (FCI documentation, "Limits for Franka
#: Research 3").
FR3_ACCELERATION_LIMIT = np.full(7, 10.0)
#: FR3 joint jerk limit, rad/s^3 (same source).
FR3_JERK_LIMIT = np.full(7, 5000.0)
#: Wall time (s) the robot's clock may stand still before the link counts as dead: a
#: time, not a number of periods (at 1 kHz three periods were 3 ms, and franky-sim's
#: clock stood 4 ms in the second period). A real arm's clock advances every
#: millisecond; franky-sim below real time stands for tens of ms (65 ms measured on
#: loaded cores); libfranka's own timeout is ~1 s.
DEAD_LINK_S = 0.1
#: Seconds a motion started from rest may take to deliver its first state before the
#: link counts as dead (4-7 ms at real time; franky-sim on a loaded machine, where it
#: runs at a fraction of real time and stalls, took over 60 ms).
START_GRACE_S = 0.5
#: Seconds :meth:`FrankyDriver.stop` waits for the arm to come to rest.
STOP_TIMEOUT_S = 1.0


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text.splitlines()[0]}" if text else type(exc).__name__


def _connect(host: str, dynamics_factor: float, realtime: bool) -> franky.Robot:
    """franky's robot at ``host``.

    Raises:
        DriverError: No robot there (one line).
    """
    try:
        return franky.Robot(
            host,
            relative_dynamics_factor=dynamics_factor,
            realtime_config=(
                franky.RealtimeConfig.Enforce if realtime else franky.RealtimeConfig.Ignore
            ),
        )
    except Exception as exc:
        raise DriverError(f"cannot connect to the robot at {host}: {_one_line(exc)}") from None


class FrankyDriver:
    """A Franka arm through franky, commanded in joint velocities.

    Args:
        host: The robot's address (franky-sim prints it: ``127.0.0.X``).
        limits: Position limits and the law's velocity bounds of the 7 joints (e.g.
            ``load_scene("fr3_sphere").kinematics().limits``); ``qdot_max`` must not
            exceed franky's velocity limit.
        dynamics_factor: franky's ``relative_dynamics_factor`` in (0, 1], which scales
            its velocity, acceleration and jerk limits. Keep 1 for servoing: below 1,
            franky reaches the law's commands later than the law expects.
        acceleration_limit: franky's joint acceleration limit (7,) rad/s^2; default the
            tighter of :data:`FR3_ACCELERATION_LIMIT` and franky's maximum.
        jerk_limit: franky's joint jerk limit (7,) rad/s^3; default the tighter of
            :data:`FR3_JERK_LIMIT` and franky's maximum.
        max_hold_s: The longest hold :meth:`send` accepts, s (the dead-man's delay).
        cutoff_frequency_hz: franky's low-pass filter on the commands, Hz (its default).
        joint_names: The joints' names, in command order.
        realtime: libfranka's ``RealtimeConfig.Enforce`` (its control thread at
            real-time priority: a real arm, on a PREEMPT_RT kernel with the user allowed
            real-time scheduling); False: ``Ignore`` (any kernel; franky-sim).
        dead_link_s: Wall time the robot's clock may stand still before the link counts
            as lost, s (default :data:`DEAD_LINK_S`).
        robot: A connected ``franky.Robot``, or a stand-in with its interface (tests),
            used instead of connecting to ``host`` (``dynamics_factor`` and
            ``realtime`` are then its own).
        wall_clock: The wall clock the dead-link watch measures on, s
            (``time.monotonic``; a test's manual clock).

    Raises:
        DriverError: Invalid arguments, no robot at ``host``, or limits franky cannot
            take.
    """

    def __init__(
        self,
        host: str,
        limits: ArmLimits,
        *,
        dynamics_factor: float = 1.0,
        acceleration_limit: Sequence[float] | np.ndarray | None = None,
        jerk_limit: Sequence[float] | np.ndarray | None = None,
        max_hold_s: float = 0.2,
        cutoff_frequency_hz: float = 100.0,
        joint_names: Sequence[str] = JOINT_NAMES,
        realtime: bool = False,
        dead_link_s: float = DEAD_LINK_S,
        robot: franky.Robot | None = None,
        wall_clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if limits.size != 7 or len(joint_names) != 7:
            raise DriverError(f"a Franka arm has 7 joints, got limits for {limits.size}")
        if not 0.0 < dynamics_factor <= 1.0:
            raise DriverError(f"dynamics_factor must be in (0, 1], got {dynamics_factor}")
        if not (math.isfinite(max_hold_s) and max_hold_s >= 0.001):
            raise DriverError(f"max_hold_s must be at least 1 ms, got {max_hold_s}")
        self.host = host
        self.limits = limits
        self.joint_names = tuple(joint_names)
        self.max_hold_s = float(max_hold_s)
        self.cutoff_frequency_hz = float(cutoff_frequency_hz)
        if not (math.isfinite(dead_link_s) and dead_link_s > 0):
            raise DriverError(f"dead_link_s must be positive, got {dead_link_s}")
        self.dead_link_s = float(dead_link_s)
        self._fault: str | None = None
        self._dead = False
        self._closed = False
        self._wall = wall_clock
        self._robot = robot if robot is not None else _connect(host, dynamics_factor, realtime)
        try:
            self._configure(acceleration_limit, jerk_limit)
        except BaseException:
            self._robot = None
            raise
        self._last_time: float | None = None
        self._advanced_at = self._wall()
        self._grace_until = 0.0

    def _configure(self, acceleration_limit, jerk_limit) -> None:
        """franky's velocity, acceleration and jerk limits (not in control yet)."""
        robot = self._robot
        velocity_max = np.asarray(robot.joint_velocity_limit.max, dtype=float)
        if np.any(self.limits.qdot_max > velocity_max):
            raise DriverError(
                f"velocity bounds {self.limits.qdot_max} exceed franky's limit {velocity_max}, "
                "which cannot be raised"
            )
        chosen = {}
        for name, given, default in (
            ("acceleration", acceleration_limit, FR3_ACCELERATION_LIMIT),
            ("jerk", jerk_limit, FR3_JERK_LIMIT),
        ):
            maximum = np.asarray(getattr(robot, f"joint_{name}_limit").max, dtype=float)
            value = np.minimum(default, maximum) if given is None else np.asarray(given, float)
            if value.shape != (7,) or not np.all((value > 0.0) & (value <= maximum)):
                raise DriverError(f"{name} limit must be 7 values in (0, {maximum}], got {value}")
            chosen[name] = value
        try:
            robot.joint_velocity_limit.set(self.limits.qdot_max.astype(float))
            robot.joint_acceleration_limit.set(chosen["acceleration"])
            robot.joint_jerk_limit.set(chosen["jerk"])
        except Exception as exc:
            raise DriverError(f"cannot set franky's limits: {_one_line(exc)}") from None
        self.acceleration_limit = chosen["acceleration"]
        self.jerk_limit = chosen["jerk"]

    @property
    def robot(self) -> franky.Robot:
        """The franky robot (its model, full state, limits); None once closed. Motions
        sent through it bypass the driver's checks."""
        return self._robot

    def _fail(self, message: str, dead: bool = False) -> DriverError:
        """Latch a fault; the error to raise."""
        self._fault = message
        self._dead = self._dead or dead
        return DriverError(message)

    def _state(self):
        """franky's state, after the dead-link check on its clock."""
        if self._closed:
            raise DriverError("the driver is closed")
        if self._dead:
            raise DriverError(self._fault)
        try:
            state = self._robot.state
        except Exception as exc:
            raise self._fail(f"link to the robot lost: {_one_line(exc)}", dead=True) from None
        robot_time = state.time.to_sec()
        now = self._wall()
        if robot_time != self._last_time:
            self._last_time, self._advanced_at = robot_time, now
            self._grace_until = 0.0
        elif now - self._advanced_at > self.dead_link_s and now > self._grace_until:
            raise self._fail(
                f"link to the robot lost: its clock has stood at {robot_time:.3f} s for "
                f"{(now - self._advanced_at) * 1e3:.0f} ms",
                dead=True,
            )
        return state

    def read(self) -> RobotState:
        """The measured state, stamped with the robot's clock (``state.time``).

        Raises:
            DriverError: If the link is lost (the robot's clock stopped).
        """
        state = self._state()
        return RobotState(
            q=np.array(state.q, dtype=float),
            qdot=np.array(state.dq, dtype=float),
            time_s=state.time.to_sec(),
        )

    def send(self, qdot: np.ndarray, hold_s: float) -> None:
        """Command ``qdot`` (7,) rad/s, held for ``hold_s`` (rounded to whole ms), then
        a smooth stop within franky's acceleration and jerk limits.

        Raises:
            DriverError: A command :func:`~qp_servo.robots.driver.check_command` refuses,
                a hold under 1 ms (``Duration(0)`` never moves) or over ``max_hold_s``, a
                faulted or closed driver; or franky refused it synchronously. Nothing is
                sent in the first cases.
        """
        if self._closed:
            raise DriverError("the driver is closed")
        if self._fault is not None:
            raise DriverError(f"refused: the driver has faulted ({self._fault}); connect again")
        command = check_command(qdot, self.limits)
        if not (math.isfinite(hold_s) and 0.001 <= hold_s <= self.max_hold_s):
            raise DriverError(
                f"refused: hold_s must be in [0.001, {self.max_hold_s}] s, got {hold_s}"
            )
        motion = franky.JointVelocityMotion(command, duration=franky.Duration(round(hold_s * 1e3)))
        starting = not self._robot.is_in_control
        try:
            self._robot.move(motion, asynchronous=True, cutoff_frequency=self.cutoff_frequency_hz)
        except Exception as exc:
            raise self._fail(f"robot refused the command: {_one_line(exc)}") from None
        if starting:
            # A new control loop: until its first packet (4-7 ms), state is the last
            # one read, however old, so the clock check waits for that packet (at most
            # START_GRACE_S).
            self._advanced_at = self._wall()
            self._grace_until = self._advanced_at + START_GRACE_S

    def poll(self) -> None:
        """Raise a fault of the running motion or a dead link; call it every period.

        Raises:
            DriverError: One line: franky's error (an aborted motion: the robot has
                stopped) or the dead link. Once raised, it is raised at every call.
        """
        if self._closed:
            raise DriverError("the driver is closed")
        if self._fault is not None:
            raise DriverError(self._fault)
        try:
            self._robot.poll_motion()
        except Exception as exc:
            raise self._fail(f"robot fault: {_one_line(exc)}") from None
        self._state()

    def stop(self) -> None:
        """Stop smoothly (``JointVelocityStopMotion``, within franky's acceleration and
        jerk limits) and wait up to :data:`STOP_TIMEOUT_S` for rest; if franky refuses,
        ``robot.stop()`` (abrupt: ~70 rad/s^2 on franky-sim). Never raises; does nothing
        on a dead link (each call would block for libfranka's ~1 s timeout)."""
        if self._closed or self._dead:
            return
        try:
            self._robot.move(franky.JointVelocityStopMotion(), asynchronous=True)
            self._robot.join_motion(STOP_TIMEOUT_S)
        except Exception:
            try:
                self._robot.stop()
            except Exception:
                pass

    def close(self) -> None:
        """Stop the arm and disconnect (idempotent). On a dead link, releasing franky's
        robot waits for libfranka's timeout (~1 s)."""
        if self._closed:
            return
        self.stop()
        self._closed = True
        self._robot = None

    def __enter__(self) -> FrankyDriver:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()
