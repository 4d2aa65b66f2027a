r"""The wall-clock loop: a law drives a robot from a camera, on absolute deadlines.

Period :math:`k` starts at :math:`t_0 + kT` (:math:`T = 1/\text{rate}`) of the loop's
clock (:mod:`.clock`); a period that ends late is counted, not made up: when the loop
is still busy past a deadline, that deadline is skipped (counted too) and the next
period starts at once. Each period:

1. ``driver.poll()``: an asynchronous robot fault ends the run;
2. the camera's newest frame (:mod:`.camera_source`) and its capture time
   :math:`t_f`;
3. the control step, the simulated loop's own (:class:`~qp_servo.loop.step.ControlStep`):
   a new frame detected (its detections undistorted through the camera's calibration,
   when the loop has one, as a simulated run's), the robot's state read (:math:`q,
   \dot q`, stamped in the robot's time), the watchdog (:class:`~.safety.Safety`: rest
   when no new frame came for ``stale_periods`` periods or the target has been lost
   longer than ``lost_timeout_s``), the law's command from an observation whose time is the
   frame's, :math:`t_f - t_0`, whose ``now_s`` is the command's, and whose ``image_q``
   is the joints at :math:`t_f` (the frame's own, or interpolated:
   :mod:`.joint_history`; the QP's world-frame target filter predicts to ``now_s``,
   which absorbs the frame-to-command latency), the command checked (finite, within
   the bounds; a refused one, or a period the watchdog rests, sends the rest ramp
   instead; a dry run sends zero), ``driver.send(command, hold)`` with a hold of
   ``hold_periods`` periods (the dead-man switch: a stalled loop stops the arm), and
   the step's :class:`~qp_servo.records.step_record.StepRecord`, with the ground truth
   when the camera knows it (the rendered eye), NaN otherwise;
4. the record goes to the metrics and the observers (the same
   :class:`~qp_servo.recording.Recorder` as a simulated run).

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

import time
from collections.abc import Callable, Sequence

import numpy as np

from ..calibration.files import MountRecord
from ..exceptions import CameraError, DriverError, LiveError, LoopFault
from ..laws.base import Law
from ..laws.presets import LawFactory
from ..lens import Lens
from ..loop.frame import Frame
from ..loop.step import ArmPose, ControlStep
from ..records.step_record import RunInfo, StepRecord
from ..robots.driver import RobotDriver
from ..robots.rest_ramp import rest_deceleration
from ..scene.contract import Scene
from ..targets.base import Detector
from ..targets.undistortion import UndistortingDetector
from .arm_pose import ArmPoses
from .camera_source import CameraSource
from .clock import Clock, WallClock
from .driven_arm import DrivenArm
from .period_metrics import LiveMetrics, PeriodTiming
from .result import LiveResult, live_result, stop_arm
from .safety import Safety, Watchdog
from .settings import LiveSettings
from .stop import StopRequest

#: Stage names reported to a timing hook, in loop order: ``poll`` (the driver's),
#: ``camera`` (the newest frame: a triggered eye renders it), ``detect``, ``state``
#: (the joint reading), ``law``, ``send`` and ``observe`` (records, metrics, observers).
STAGES = ("poll", "camera", "detect", "state", "law", "send", "observe")


class LiveLoop:
    """A law driving a robot from a camera in wall-clock time (module docstring).

    Args:
        driver: The robot (:class:`~qp_servo.robots.driver.RobotDriver`); its joints
            are the scene's controlled joints, in the same order.
        camera: The camera (:class:`~.camera_source.CameraSource`); without a
            calibration its intrinsics are the law's camera model.
        law_factory: Builds the law (:func:`~qp_servo.laws.presets.make_factory`).
        scene: The arm's scene: the law's kinematics and bounds (its dynamic-mode
            velocity bounds), the target's geometry, the records' body poses.
        settings: Rate, duration, hold, watchdog, dry run.
        detector: Image -> detection (default: the scene target's).
        calibration: The camera's lens as its calibration says (intrinsics and
            distortion, :meth:`~qp_servo.lens.Lens.load`), or None: the detections are
            undistorted through it and the law works in its pinhole, as a simulated
            run with the scenario's ``intrinsics``.
        camera_mount: Where the calibration says the camera is on the arm
            (:func:`~qp_servo.calibration.load_mount`), or None: the law's model of the
            arm carries its camera there (and the records' camera pose, when the
            camera knows no truth).
        clock: The loop's clock (default: :class:`~.clock.WallClock`); the camera and a
            simulated driver must use the same one.
        target_rotation: The target's orientation, world-from-target (records and the
            recording's drawing); default: the identity.
        timing: Called with (stage, seconds on ``clock``) for every stage of every
            period (:data:`STAGES`).
        stopwatch: The law's timer, s (the records' ``law_time_us``).

    Raises:
        LiveError: The driver's joints are not the scene's, its velocity bounds are
            below the law's, or the hold is longer than the driver accepts.
        CalibrationError: A calibration for another image size than the camera's.
        SceneError: A mount whose parent the scene does not have.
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
        calibration: Lens | None = None,
        camera_mount: MountRecord | None = None,
        clock: Clock | None = None,
        target_rotation: np.ndarray | None = None,
        timing: Callable[[str, float], None] | None = None,
        stopwatch: Callable[[], float] = time.perf_counter,
    ) -> None:
        settings = settings or LiveSettings()
        if scene.robot != "arm":
            raise LiveError(f"the live loop drives an arm; scene {scene.name} is a {scene.robot}")
        if tuple(driver.joint_names) != tuple(scene.joints):
            raise LiveError(
                f"the robot's joints {', '.join(driver.joint_names)} are not scene "
                f"{scene.name}'s controlled joints {', '.join(scene.joints)}"
            )
        self.kinematics = scene.kinematics(kinematic=False, camera_mount=camera_mount)
        self.camera_mount = camera_mount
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
        #: The camera the images come from (a rendered eye's: the ground truth's).
        self.intrinsics = camera.intrinsics
        #: The camera the law believes in: the calibration's pinhole, else the camera's.
        self.law_intrinsics = self.intrinsics
        if calibration is not None:
            calibration.check_size(self.intrinsics.width, self.intrinsics.height)
            self.law_intrinsics = calibration.pinhole
        self.target = scene.target
        self.law: Law = law_factory(self.kinematics, self.law_intrinsics, self.target, self.period)
        detector = self.target.detector() if detector is None else detector
        self.detector = (
            detector if calibration is None else UndistortingDetector(detector, calibration)
        )
        self.poses = ArmPoses(scene)
        self.model = scene.model
        self.arm_bodies = self.poses.bodies
        n, decel = len(scene.joints), settings.rest_deceleration
        try:
            self.rest_deceleration = rest_deceleration(n, decel, self.limits.qddot_max)
        except ValueError as exc:
            raise LiveError(f"rest_deceleration: {exc}") from None
        self.target_rotation = np.eye(3) if target_rotation is None else np.array(target_rotation)
        self.safety = Safety(
            self.limits,
            self.rest_deceleration,
            self.period,
            Watchdog(settings.stale_periods, settings.lost_timeout_s),
        )
        self.timing = timing
        self.stopwatch = stopwatch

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
            law_intrinsics=self.law_intrinsics,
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
            metrics: The accumulator (default: a new :class:`~.period_metrics.LiveMetrics`).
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
        clock, s = self.clock, self.settings
        size = (self.intrinsics.width, self.intrinsics.height)
        metrics = metrics or LiveMetrics(self.limits, s.rate_hz, image_size=size)
        fault: str | None = None
        reason = "duration"
        t0: float | None = None
        k = 0
        try:
            self.camera.start(clock.now())
            first = self._first_frame(stop)
            t0 = clock.now()
            self.safety.start(first.time_s - t0)
            step = self._step(t0, stop, keep_images)
            step.start()
            while s.n_steps is None or k < s.n_steps:
                if not clock.sleep_until(t0 + k * self.period, stop):
                    reason = stop.reason or "stopped"
                    break
                period = self._period(k, step, t0, metrics, observers)
                if period is None:  # A stop requested during the period's work.
                    reason = stop.reason or "stopped"
                    break
                k += 1 + period.skipped
                if progress is not None and s.n_steps is not None:
                    progress(min(k, s.n_steps), s.n_steps)
        except DriverError as exc:
            fault, reason = f"robot: {exc}", "fault"
        except CameraError as exc:
            fault, reason = f"camera: {exc}", "fault"
        finally:
            report = stop_arm(self.driver, self.clock, reason, stop, t0)
        result = live_result(metrics, report, self.safety.events, self.settings.dry_run)
        if fault is not None:
            raise LoopFault(fault, result)
        return result

    def _step(self, t0: float, stop: StopRequest, keep_images: bool) -> ControlStep:
        """The run's control step: this loop's robot, clock and supervisor."""
        arm = DrivenArm(
            self.driver, self.clock.now, self._pose_at, self.hold_s, self.settings.dry_run
        )
        return ControlStep(
            self.law,
            self.detector,
            self.target,
            arm,
            law_intrinsics=self.law_intrinsics,
            truth_intrinsics=self.intrinsics,
            clock=self.clock.now,
            origin=t0,
            supervisor=self.safety,
            stopped=stop.is_set,
            stopwatch=self.stopwatch,
            keep_images=keep_images,
        )

    def _pose_at(self, q: np.ndarray) -> ArmPose:
        """The arm at joints ``q``; its camera where the mount says, when one is given."""
        rot, pos, body_p, body_q = self.poses.at(q)
        if self.camera_mount is not None:
            rot, pos = self.kinematics.camera_pose(q)
        return ArmPose(rot, pos, body_p, body_q)

    def _period(self, k, step: ControlStep, t0, metrics, observers) -> PeriodTiming | None:
        """Period ``k``: poll, the newest frame, the step, its record to the metrics and
        observers; its timing (None: stopped before its command was sent)."""
        clock = self.clock
        start, wall = clock.now(), time.monotonic()
        self.driver.poll()
        polled = clock.now()
        frame = self.camera.latest()
        taken = clock.now()
        done = step(k, frame)
        if done is None:
            return None
        record, m = done.record, done.marks
        metrics(record)
        for observer in observers:
            observer(record)
        if self.timing is not None:
            marks = (start, polled, taken, m.detected, m.ready, m.computed, m.sent, clock.now())
            for stage, a, b in zip(STAGES, marks[:-1], marks[1:], strict=True):
                self.timing(stage, b - a)
        after = int((clock.now() - t0) // self.period)
        if self.settings.n_steps is not None:  # A deadline past the run's end is none.
            after = min(after, self.settings.n_steps)
        skipped = max(0, after - (k + 1))
        timing = PeriodTiming(
            k,
            start - t0,
            record.command_time_s,
            record.time_s,
            done.new_frame,
            done.state.time_s,
            record.command_time_s > (k + 1) * self.period,
            skipped,
            done.mode,
            wall,
        )
        metrics.add_period(timing)
        return timing
