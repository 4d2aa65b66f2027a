r"""The wall-clock loop: a law drives a robot from a camera, on absolute deadlines.

Period :math:`k` starts at :math:`t_0 + kT` (:math:`T = 1/\text{rate}`) of the loop's
clock (:mod:`.clock`); a period that ends late is counted, not made up: when the loop
is still busy past a deadline, that deadline is skipped (counted too) and the next
period starts at once. Each period:

1. ``driver.poll()``: an asynchronous robot fault ends the run;
2. the camera's newest frame (:mod:`.camera_source`) and its capture time
   :math:`t_f`; if it is new, the detector finds the target in it;
3. the robot's state (:math:`q, \dot q`, stamped in the robot's time), read after
   the detection so that the law acts from the freshest joints;
4. the watchdog (:mod:`.safety`) asks for rest when no new frame came for
   ``stale_periods`` periods or the target has been lost longer than
   ``lost_timeout_s``;
5. the law (the same objects as the simulated loop's) computes a command from an
   :class:`~qp_servo.laws.base.Observation` whose time is the frame's,
   :math:`t_f - t_0`, whose ``now_s`` is the command's, and whose ``image_q`` is the
   joints at :math:`t_f` (the frame's own, or interpolated: :mod:`.joint_history`);
   the QP's world-frame target filter predicts to ``now_s``, which absorbs the
   frame-to-command latency;
6. the command is checked (finite, within the bounds, :mod:`.safety`); a refused one,
   or a period the watchdog rests, sends the rest ramp instead; a dry run sends zero;
7. ``driver.send(command, hold)`` with a hold of ``hold_periods`` periods (the
   dead-man switch: a stalled loop stops the arm);
8. a :class:`~qp_servo.loop.step_record.StepRecord` goes to the metrics and the
   observers (the same :class:`~qp_servo.recording.Recorder` as a simulated run), with
   the ground truth when the camera knows it (the rendered eye), NaN otherwise.

After the law has been overridden (rest, refusal) it is reset from the command the
robot is executing before it drives again. The run ends after ``duration_s``, on a
:class:`~.stop.StopRequest` (SIGINT, SIGTERM: the sleep wakes at once, and a request
during a period's work ends it before its command is sent, so the stop is issued
within one period), or on a fault of the robot or the camera; in every case
the arm is stopped (``driver.stop()``, where the link allows it) before
:meth:`LiveLoop.run` returns or raises :class:`~qp_servo.exceptions.LoopFault`.

Seams: the loop takes its parts as arguments (driver, camera, law factory, scene,
detector, clock, stop request, metrics, observers): a test passes a
:class:`~.clock.ManualClock`, a camera that freezes or a law that returns NaN.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..camera import world_to_camera
from ..exceptions import CameraError, DriverError, LiveError, LoopFault
from ..laws.base import Law, Observation
from ..laws.presets import LawFactory
from ..loop.step_measures import descriptor_view, truth_errors
from ..loop.step_record import RunInfo, StepRecord
from ..robots.driver import RobotDriver
from ..scene.contract import Scene
from ..targets.base import Detector
from .arm_pose import ArmPoses
from .camera_source import CameraSource, Frame
from .clock import Clock, WallClock
from .joint_history import JointHistory
from .metrics import LiveMetrics, PeriodTiming
from .safety import Watchdog, checked_command, rest_step
from .stop import StopRequest

#: Deceleration of the rest ramp, rad/s^2, when the scene declares no acceleration bound.
DEFAULT_REST_DECELERATION = 2.0
#: Stage names reported to a timing hook, in loop order: ``poll`` (the driver's),
#: ``camera`` (the newest frame: a triggered eye renders it), ``detect``, ``state``
#: (the joint reading), ``law``, ``send`` and ``observe`` (records, metrics, observers).
STAGES = ("poll", "camera", "detect", "state", "law", "send", "observe")
#: Events kept in a result (the first ones: a law refused every period says so once).
MAX_EVENTS = 20
#: At rest: every joint slower than this, rad/s (franky-sim's friction leaves ~0.003).
REST_SPEED = 0.01
#: The longest the final stop is watched, robot seconds.
SETTLE_S = 0.5


@dataclass(frozen=True)
class LiveSettings:
    """How the wall-clock loop runs.

    Attributes:
        rate_hz: Control rate, Hz.
        duration_s: Length of the run, s (wall clock), or None: until stopped.
        hold_periods: The dead-man hold of each command, in periods.
        stale_periods: Periods without a new frame after which the arm rests.
        lost_timeout_s: Seconds without a usable target after which the arm rests.
        dry_run: Run everything but send zero.
        first_frame_timeout_s: Seconds to wait for the camera's first frame.
        rest_deceleration: The rest ramp's deceleration, rad/s^2 (one value or one per
            joint); None: the scene's acceleration bounds, else
            :data:`DEFAULT_REST_DECELERATION`.
    """

    rate_hz: float = 50.0
    duration_s: float | None = 20.0
    hold_periods: float = 3.0
    stale_periods: int = 3
    lost_timeout_s: float = 0.5
    dry_run: bool = False
    first_frame_timeout_s: float = 5.0
    rest_deceleration: float | tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        for key in ("rate_hz", "hold_periods", "lost_timeout_s", "first_frame_timeout_s"):
            value = getattr(self, key)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise LiveError(f"{key} must be a positive number, got {value!r}")
        if self.duration_s is not None and not (
            math.isfinite(self.duration_s) and self.duration_s > 0.0
        ):
            raise LiveError(f"duration_s must be positive or None, got {self.duration_s!r}")
        if int(self.stale_periods) != self.stale_periods or self.stale_periods < 1:
            raise LiveError(f"stale_periods must be a whole number >= 1, got {self.stale_periods}")

    @property
    def period(self) -> float:
        """:math:`T = 1/\\text{rate}`, s."""
        return 1.0 / self.rate_hz

    @property
    def n_steps(self) -> int | None:
        """Periods in the run (None: until stopped)."""
        if self.duration_s is None:
            return None
        return max(1, round(self.duration_s * self.rate_hz))


@dataclass(frozen=True)
class StopReport:
    """How the run's end stopped the arm (loop clock, s from :math:`t_0`; robot clock).

    Attributes:
        reason: ``duration``, the stop request's reason (``SIGINT``...), or ``fault``.
        issue_delay_s: Wall seconds from the stop request (a signal's arrival) to
            ``driver.stop()``, or None when none was requested.
        issued_s: When ``driver.stop()`` was called.
        robot_time_issued_s: The robot's clock then (None: link lost).
        robot_time_after_s: The robot's clock at the first reading at rest after
            ``driver.stop()`` (or the last reading, if it never was), or None.
        qdot_after: The largest measured :math:`|\\dot q_i|` then, rad/s, or None.
        qdot_after_joints: Each joint's measured velocity then, rad/s, or None.
        at_rest: Whether every joint was seen slower than :data:`REST_SPEED`.
    """

    reason: str
    issue_delay_s: float | None
    issued_s: float
    robot_time_issued_s: float | None
    robot_time_after_s: float | None
    qdot_after: float | None
    qdot_after_joints: tuple[float, ...] | None = None
    at_rest: bool = False

    @property
    def robot_stop_s(self) -> float | None:
        """Robot seconds from the stop's issue to the first reading at rest (to within
        a millisecond of polling), or None if it was not seen at rest."""
        if not self.at_rest or self.robot_time_issued_s is None:
            return None
        return self.robot_time_after_s - self.robot_time_issued_s


@dataclass
class LiveResult:
    """A finished (or faulted) run.

    Attributes:
        metrics: :meth:`~.metrics.LiveMetrics.summary` (JSON-ready), with the stop:
            ``dry_run``, ``stop_reason``, ``stop_issued_after_s`` (wall clock, from the
            stop request to ``driver.stop()``), ``stop_robot_s`` (robot clock, from
            ``driver.stop()`` to rest) and ``stop_qdot_after`` (rad/s, then).
        series: Per-step series (:meth:`~qp_servo.metrics.MetricsAccumulator.series`).
        periods: Every period's timing.
        stop: How the arm was stopped at the end.
        events: What the loop did that a user should know (rests, refusals), first
            :data:`MAX_EVENTS`, each one line.
    """

    metrics: dict
    series: dict[str, list[float]]
    periods: list[PeriodTiming]
    stop: StopReport
    events: list[str] = field(default_factory=list)


class LiveLoop:
    """A law driving a robot from a camera in wall-clock time (module docstring).

    Args:
        driver: The robot (:class:`~qp_servo.robots.driver.RobotDriver`); its joints
            are the scene's controlled joints, in the same order.
        camera: The camera (:class:`~.camera_source.CameraSource`); its intrinsics are
            the law's camera model.
        law_factory: Builds the law (:func:`~qp_servo.laws.presets.make_factory`).
        scene: The arm's scene: the law's kinematics and bounds (its dynamic-mode
            velocity bounds), the target's geometry, the records' body poses.
        settings: Rate, duration, hold, watchdog, dry run.
        detector: Image -> detection (default: the scene target's).
        clock: The loop's clock (default: :class:`~.clock.WallClock`); the camera and a
            simulated driver must use the same one.
        target_rotation: The target's orientation, world-from-target (records and the
            recording's drawing); default: the identity.
        timing: Called with (stage, seconds on ``clock``) for every stage of every
            period (:data:`STAGES`).

    Raises:
        LiveError: The driver's joints are not the scene's, its velocity bounds are
            below the law's, or the hold is longer than the driver accepts.
    """

    def __init__(
        self,
        driver: RobotDriver,
        camera: CameraSource,
        law_factory: LawFactory,
        scene: Scene,
        settings: LiveSettings | None = None,
        *,
        detector: Detector | None = None,
        clock: Clock | None = None,
        target_rotation: np.ndarray | None = None,
        timing: Callable[[str, float], None] | None = None,
    ) -> None:
        settings = settings or LiveSettings()
        if scene.robot != "arm":
            raise LiveError(f"the live loop drives an arm; scene {scene.name} is a {scene.robot}")
        if tuple(driver.joint_names) != tuple(scene.joints):
            raise LiveError(
                f"the robot's joints {', '.join(driver.joint_names)} are not scene "
                f"{scene.name}'s controlled joints {', '.join(scene.joints)}"
            )
        self.kinematics = scene.kinematics(kinematic=False)
        self.limits = self.kinematics.limits
        over = self.limits.qdot_max > driver.limits.qdot_max * (1.0 + 1e-9)
        if np.any(over):
            j = int(np.flatnonzero(over)[0])
            raise LiveError(
                f"the law's velocity bound of {scene.joints[j]} ({self.limits.qdot_max[j]:g} "
                f"rad/s) exceeds the robot driver's ({driver.limits.qdot_max[j]:g} rad/s)"
            )
        self.settings = settings
        self.period = settings.period
        self.hold_s = settings.hold_periods * self.period
        max_hold = getattr(driver, "max_hold_s", None)
        if max_hold is not None and self.hold_s > max_hold:
            raise LiveError(
                f"a hold of {settings.hold_periods:g} periods ({self.hold_s:.3f} s) is longer "
                f"than the driver accepts ({max_hold:g} s): raise the rate or lower the hold"
            )
        self.driver = driver
        self.camera = camera
        self.scene = scene
        self.clock = clock or WallClock()
        self.intrinsics = camera.intrinsics
        self.target = scene.target
        self.law: Law = law_factory(self.kinematics, self.intrinsics, self.target, self.period)
        self.detector = self.target.detector() if detector is None else detector
        self.poses = ArmPoses(scene)
        self.model = scene.model
        self.arm_bodies = self.poses.bodies
        n = len(scene.joints)
        decel = settings.rest_deceleration
        if decel is None:
            decel = self.limits.qddot_max
        if decel is None:
            decel = DEFAULT_REST_DECELERATION
        self.rest_deceleration = np.broadcast_to(np.asarray(decel, dtype=float), (n,)).copy()
        if not np.all(np.isfinite(self.rest_deceleration) & (self.rest_deceleration > 0.0)):
            raise LiveError(f"rest_deceleration must be positive, got {self.rest_deceleration}")
        self.target_rotation = np.eye(3) if target_rotation is None else np.array(target_rotation)
        self.watchdog = Watchdog(settings.stale_periods, settings.lost_timeout_s)
        self.timing = timing

    def info(self, controller_name: str) -> RunInfo:
        """The run's constants, for recordings (as the simulated loop's)."""
        return RunInfo.of_law(
            self.law,
            controller_name,
            intrinsics=self.intrinsics,
            rate_hz=self.settings.rate_hz,
            limits=self.limits,
            joint_names=tuple(self.scene.joints),
            target=self.target,
            target_rotation=self.target_rotation,
            scene=self.scene.name,
            robot=self.scene.robot,
        )

    # ------------------------------------------------------------------ run

    def _first_frame(self, stop: StopRequest) -> Frame:
        """Wait for the camera's first frame.

        Raises:
            LiveError: None within ``first_frame_timeout_s``, or stopped first.
        """
        clock = self.clock
        deadline = clock.now() + self.settings.first_frame_timeout_s
        while True:
            frame = self.camera.latest()
            if frame is not None:
                return frame
            if clock.now() >= deadline:
                raise LiveError(
                    f"no frame from the camera within {self.settings.first_frame_timeout_s:g} s"
                )
            if not clock.sleep_until(clock.now() + 0.002, stop):
                raise LiveError(f"stopped ({stop.reason}) before the camera's first frame")

    def run(
        self,
        observers: Sequence[Callable[[StepRecord], None]] = (),
        *,
        keep_images: bool = False,
        metrics: LiveMetrics | None = None,
        stop: StopRequest | None = None,
        progress: Callable[[int, int], None] | None = None,
    ) -> LiveResult:
        """Run until the duration has passed, ``stop`` is set, or a fault.

        Args:
            observers: Called with each period's record (e.g. a Rerun recorder).
            keep_images: Put the frame in the records (recording needs it).
            metrics: The accumulator (default: a new :class:`~.metrics.LiveMetrics`).
            stop: Ends the run when set (e.g. by :func:`~.stop.stop_on_signals`).
            progress: Called with (period, total) after each period (with a duration).

        Returns:
            The run: metrics, series, timings, the final stop and the events.

        Raises:
            LoopFault: The robot or the camera failed; the arm was stopped where the
                link allowed it; ``.result`` holds the run so far.
            LiveError: No first frame.
        """
        own_stop = stop is None
        stop = StopRequest() if stop is None else stop
        try:
            return self._run(observers, keep_images, metrics, stop, progress)
        finally:
            if own_stop:
                stop.close()

    def _run(self, observers, keep_images, metrics, stop, progress) -> LiveResult:
        clock, driver, law, s = self.clock, self.driver, self.law, self.settings
        period, n_steps = self.period, s.n_steps
        size = (self.intrinsics.width, self.intrinsics.height)
        metrics = metrics or LiveMetrics(self.limits, s.rate_hz, image_size=size)
        descriptor = law.descriptor
        desired_points = descriptor.image_points(law.s_star, self.intrinsics)
        self.detector.reset()
        law.reset()
        history = JointHistory()
        events: list[str] = []
        zero = np.zeros(len(self.scene.joints))
        sent = zero.copy()
        overridden = False
        fault: str | None = None
        reason = "duration"
        last_index: int | None = None
        last_clean = None
        last_verdict: str | None = None

        def event(text: str) -> None:
            if len(events) < MAX_EVENTS:
                events.append(text)

        t0: float | None = None
        k = 0
        try:
            self.camera.start(clock.now())
            first = self._first_frame(stop)
            t0 = clock.now()
            self.watchdog.reset(0, first.time_s - t0)
            while n_steps is None or k < n_steps:
                if not clock.sleep_until(t0 + k * period, stop):
                    reason = stop.reason or "stopped"
                    break
                start, wall = clock.now(), time.monotonic()
                driver.poll()
                c0 = clock.now()
                frame = self.camera.latest()
                c1 = clock.now()
                new = frame.index != last_index
                last_index = frame.index
                frame_t = frame.time_s - t0
                clean = self.detector(frame.image) if new else None
                if new:
                    last_clean = clean
                c2 = clock.now()
                state = driver.read()  # After detection: the freshest joints for the law.
                history.add(clock.now(), state.q)
                seen = clean is not None and descriptor.usable(clean)
                verdict = self.watchdog.update(k, new, frame_t, seen)
                if verdict != last_verdict:
                    if verdict is not None:
                        event(f"{start - t0:.2f} s: rest ({self._why(verdict)})")
                    elif last_verdict is not None:
                        event(f"{start - t0:.2f} s: servoing again")
                    last_verdict = verdict
                if verdict is None and overridden:
                    law.reset(previous=sent)  # From what the robot is executing.
                    overridden = False
                if stop.is_set():  # Before the law's work, too.
                    reason = stop.reason or "stopped"
                    break
                image_q = frame.q if frame.q is not None else history.at(frame.time_s)
                obs = Observation(
                    frame_t,
                    state.q,
                    state.qdot,
                    clean,
                    new_frame=new,
                    image_q=image_q,
                    now_s=clock.now() - t0,
                )
                c3 = clock.now()
                l0 = time.perf_counter()
                command = law.compute(obs)
                law_us = (time.perf_counter() - l0) * 1e6
                c4 = clock.now()
                qdot_law = np.asarray(command.qdot, dtype=float)
                if verdict is not None:
                    out = rest_step(sent, self.rest_deceleration, period)
                    mode, overridden = "rest", True
                else:
                    out, why = checked_command(qdot_law, self.limits)
                    mode = "servo"
                    if out is None:
                        event(f"{start - t0:.2f} s: law command not sent: {why}")
                        out = rest_step(sent, self.rest_deceleration, period)
                        mode, overridden = "refused", True
                if stop.is_set():  # Requested during this period: stop, send nothing.
                    reason = stop.reason or "stopped"
                    break
                to_send = zero if s.dry_run else out
                driver.send(to_send, self.hold_s)
                sent_at = clock.now()
                sent = to_send
                record = self._record(
                    k, frame, frame_t, state, image_q, last_clean, new, command, out, mode,
                    law_us, desired_points, keep_images, obs,
                )  # fmt: skip
                metrics(record)
                for observer in observers:
                    observer(record)
                if self.timing is not None:
                    done = clock.now()
                    marks = (start, c0, c1, c2, c3, c4, sent_at, done)
                    for stage, a, b in zip(STAGES, marks[:-1], marks[1:], strict=True):
                        self.timing(stage, b - a)
                late = sent_at - t0 > (k + 1) * period
                after = int((clock.now() - t0) // period)
                skipped = max(0, after - (k + 1))
                metrics.add_period(
                    PeriodTiming(
                        k,
                        start - t0,
                        sent_at - t0,
                        frame_t,
                        new,
                        state.time_s,
                        late,
                        skipped,
                        mode,
                        wall,
                    )  # fmt: skip
                )
                k += 1 + skipped
                if progress is not None and n_steps is not None:
                    progress(min(k, n_steps), n_steps)
        except DriverError as exc:
            fault, reason = f"robot: {exc}", "fault"
        except CameraError as exc:
            fault, reason = f"camera: {exc}", "fault"
        finally:
            report = self._stop(reason, stop, t0)
        result = self._result(metrics, report, events)
        if fault is not None:
            raise LoopFault(fault, result)
        return result

    @staticmethod
    def _why(verdict: str) -> str:
        return {"camera": "no new camera frame", "lost": "target lost"}.get(verdict, verdict)

    def _record(
        self, k, frame, frame_t, state, image_q, clean, new, command, out, mode, law_us,
        desired_points, keep_images, obs,
    ) -> StepRecord:  # fmt: skip
        """The period's record: the robot's measured state, the command it was given
        (in a dry run: what it would have been), the truth when the camera knows it."""
        rot, pos, body_p, body_q = self.poses.at(image_q)
        truth = frame.truth
        depth_star = self.law.descriptor.desired_depth
        if truth is not None:
            rot, pos = truth.camera_rotation, truth.camera_position
            target_position = truth.target_position
            p_cam = world_to_camera(target_position, rot, pos)
            center, depth = truth_errors(
                self.target, self.intrinsics, depth_star, rot.T @ truth.target_rotation, p_cam
            )
        else:
            target_position = np.full(3, np.nan)
            center = depth = float("nan")
        mae, points, error = descriptor_view(self.law, self.intrinsics, clean, command, new)
        return StepRecord(
            step=k,
            time_s=frame_t,
            image=frame.image if keep_images else None,
            detected=clean is not None,
            image_points=points,
            desired_image_points=desired_points,
            error=error,
            mae_px=mae,
            center_error_px=center,
            depth_error_m=depth,
            q=state.q,
            qdot=state.qdot,
            qdot_cmd=np.array(out, dtype=float),
            law_time_us=law_us,
            solver_status=command.status if mode == "servo" else mode,
            target_position=np.array(target_position, dtype=float),
            camera_rotation=rot,
            camera_position=pos,
            body_positions=body_p,
            body_quaternions=body_q,
            observation=obs,
        )

    def _stop(self, reason: str, stop: StopRequest, t0: float | None) -> StopReport:
        """Stop the arm (never raises), then watch it come to rest in the robot's clock:
        readings about every millisecond until every joint is slower than
        :data:`REST_SPEED`, for at most :data:`SETTLE_S` of robot time (or twice that of
        wall time)."""
        driver = self.driver
        issued_wall = time.monotonic()
        try:
            issued = self.clock.now()  # A robot's clock fails with its link.
        except DriverError:
            issued = math.nan
        t0 = issued if t0 is None else t0
        before = after = None
        try:
            before = driver.read()
        except DriverError:
            pass
        driver.stop()
        at_rest = False
        if before is not None:
            wall_end = time.monotonic() + 2.0 * SETTLE_S
            try:
                while True:
                    after = driver.read()
                    at_rest = bool(np.max(np.abs(after.qdot)) < REST_SPEED)
                    late = after.time_s - before.time_s > SETTLE_S
                    if at_rest or late or time.monotonic() > wall_end:
                        break
                    time.sleep(0.001)
            except DriverError:
                pass
        return StopReport(
            reason=reason,
            issue_delay_s=None if stop.wall_s is None else issued_wall - stop.wall_s,
            issued_s=issued - t0,
            robot_time_issued_s=None if before is None else before.time_s,
            robot_time_after_s=None if after is None else after.time_s,
            qdot_after=None if after is None else float(np.max(np.abs(after.qdot))),
            qdot_after_joints=None if after is None else tuple(float(v) for v in after.qdot),
            at_rest=at_rest,
        )

    def _result(self, metrics: LiveMetrics, report: StopReport, events: list[str]) -> LiveResult:
        if metrics.periods:
            summary = metrics.summary()
        else:
            summary = {"steps": 0}
        summary |= {
            "dry_run": self.settings.dry_run,
            "stop_reason": report.reason,
            "stop_issued_after_s": report.issue_delay_s,
            "stop_robot_s": report.robot_stop_s,
            "stop_at_rest": report.at_rest,
            "stop_qdot_after": report.qdot_after,
            "stop_qdot_after_joints": (
                None if report.qdot_after_joints is None else list(report.qdot_after_joints)
            ),
        }
        series = metrics.series() if metrics.periods else {}
        return LiveResult(summary, series, list(metrics.periods), report, events)
