r"""The closed loop: physics, render, detect, features, law, command.

One control step :math:`k` at :math:`t_k = kT` (:math:`T = 1/\text{rate}`):

1. the target (a mocap body) is placed at its trajectory position;
2. the eye camera renders an RGB image of the current state;
3. the ``detector`` finds the target in it; the ``faults`` model (noise, dropped
   frames, latency) decides what reaches the law;
4. the law computes a command from that detection and the measured joints only
   (never the ground truth), and returns the features it used;
5. the robot executes the command for :math:`T`: the physics in whole steps that fill
   the period exactly (the model's timestep is shortened if it does not divide
   :math:`T`), or, with ``kinematic``, :math:`q_{k+1} = q_k + T \dot q_{cmd}`; a free
   camera integrates its twist exactly on SE(3).

Ground truth (the target's true pose in the camera frame) is read only for the
metrics and recordings. Everything random draws from one seeded generator, so a
run is deterministic for its seed.

Seams: the loop takes its parts as arguments (the scene, the law factory, the
detector, the fault model, the metrics accumulator and a per-stage timing hook), so
a benchmark or a test replaces a part by passing another, never by patching.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from ..calibration.files import load_mount
from ..camera import CameraIntrinsics, world_to_camera
from ..exceptions import InvalidScenario
from ..laws.base import Law, Observation
from ..laws.presets import LawFactory
from ..lens import Lens
from ..metrics import MetricsAccumulator
from ..rendering.distorted import DistortedRenderer
from ..rendering.renderer import EyeRenderer
from ..robots.limits import ArmLimits
from ..scenario import Scenario
from ..scene.contract import Scene, load_scene, reset_to_home, scene_name
from ..scene.files import scene_path
from ..targets.base import Detector
from ..targets.undistortion import UndistortingDetector
from .faults import CameraFaults
from .placement import check_in_view, place_target, resolve_start_pose
from .step_measures import descriptor_view, truth_errors
from .step_record import RunInfo, StepRecord

#: A timing hook: called with a stage name and its wall time in seconds. Stages:
#: ``scene`` (target and kinematics), ``render``, ``detect``, ``law``, ``observe``
#: (ground truth, metrics, observers) and ``physics``.
TimingHook = Callable[[str, float], None]

#: Stage names reported to a :data:`TimingHook`, in loop order.
STAGES = ("scene", "render", "detect", "law", "observe", "physics")


@dataclass
class RunResult:
    """A finished run: its metrics (JSON-ready) and per-step series."""

    metrics: dict
    series: dict[str, list[float]] = field(default_factory=dict)


def physics_steps(period: float, timestep: float) -> tuple[int, float]:
    """Whole physics steps per control period and the timestep that fills it exactly.

    ``n = ceil(T / dt)`` (with a 1e-9 tolerance), timestep ``T / n`` <= ``dt``: the
    simulated time of a control step is exactly ``T`` at every rate.
    """
    n = max(1, math.ceil(period / timestep - 1e-9))
    exact = abs(n * timestep - period) <= 1e-12 * period
    return n, (timestep if exact else period / n)


class ClosedLoop:
    """A simulated episode of one law on one scenario and scene.

    Args:
        scenario: Start configuration, trajectory, duration, rate, faults...
        law_factory: Builds the law from the robot's kinematics (a private model
            without the target), the intrinsics, the target and the period
            (e.g. :func:`~qp_servo.laws.presets.make_factory`).
        scene: A :class:`~qp_servo.scene.Scene`, a built-in scene name or an MJCF path;
            None: the scenario's scene, else the default of ``robot``.
        robot: ``arm`` or ``free-camera`` (when ``scene`` is not a Scene).
        detector: Image -> detection (default: the target's own,
            :meth:`~qp_servo.targets.base.Target.detector`); with the scenario's
            ``intrinsics`` its detections are undistorted through them
            (:class:`~qp_servo.targets.undistortion.UndistortingDetector`).
        faults: The camera fault model (default: the scenario's noise, drops and
            latency).
        velocity_limit: Velocity bound for joints without an actuator ctrlrange in
            kinematic mode (and the free camera's linear bound).
        timing: Called with (stage, seconds) for every stage of every step.

    Camera: the scenario's ``distortion`` is the real camera's lens (the images are
    rendered through it); its ``intrinsics`` and ``camera_mount`` are what the law
    believes of the camera (its pinhole, and its own model's camera), from the
    calibration files. The metrics measure in the MuJoCo camera's pinhole.

    Raises:
        SceneError: The scene breaks the contract (one line naming what is missing).
        InvalidScenario: The scenario does not fit the scene (q0's length, its scene).
        CalibrationError: A calibration file that cannot be read or is for another
            image size, or a distortion that folds the image.
    """

    def __init__(
        self,
        scenario: Scenario,
        law_factory: LawFactory,
        scene: Scene | str | None = None,
        *,
        robot: str = "arm",
        detector: Detector | None = None,
        faults: CameraFaults | None = None,
        velocity_limit: float | None = None,
        timing: TimingHook | None = None,
    ) -> None:
        self.scenario = scenario
        resolved = _resolve_scene(scene, scenario, robot)
        # The loop sets the model's timestep (and a scenario's fovy): on its own copy, so
        # that the caller's Scene, and the next loop built on it, keep theirs.
        self.scene = dataclasses.replace(resolved, model=copy.copy(resolved.model))
        self.model = self.scene.model
        self.data = mujoco.MjData(self.model)
        self.period = scenario.dt
        steps, timestep = physics_steps(self.period, self.model.opt.timestep)
        self.model.opt.timestep = timestep
        cam = self.scene.camera
        if scenario.fovy_deg is not None:
            self.model.cam_fovy[self.model.camera(cam).id] = scenario.fovy_deg
        #: The MuJoCo camera's pinhole: the truth the metrics measure in.
        self.intrinsics = CameraIntrinsics.from_model(
            self.model, cam, scenario.width, scenario.height
        )
        #: The camera the images come from (the pinhole seen through the scenario's
        #: distortion).
        self.camera_lens = Lens.from_intrinsics(self.intrinsics, scenario.distortion)
        self.camera_lens.check_invertible()
        law_lens = None if scenario.intrinsics is None else Lens.load(scenario.intrinsics)
        if law_lens is not None:
            law_lens.check_size(scenario.width, scenario.height, "the scenario's images")
        mount = None if scenario.camera_mount is None else load_mount(scenario.camera_mount)
        kinematics = self.scene.kinematics(scenario.kinematic, velocity_limit)
        self._truth_kinematics = kinematics  # The robot itself (a start pose's reach).
        self.robot = self.scene.simulated_robot(kinematics, scenario.kinematic, steps)
        self.limits = kinematics.limits
        self.q0 = self._start(scenario)
        # The law gets its own model of the robot alone: it cannot see the target. Its
        # camera is where the calibration says (camera_mount) and as the calibration
        # says (intrinsics); the simulation keeps the truth.
        if mount is not None:
            kinematics = self.scene.kinematics(scenario.kinematic, velocity_limit, mount)
        #: The camera the law believes in: the calibration's pinhole, else the truth's.
        self.law_intrinsics = self.intrinsics if law_lens is None else law_lens.pinhole
        self.target = self.scene.target
        self.law: Law = law_factory(kinematics, self.law_intrinsics, self.target, self.period)
        detector = self.target.detector() if detector is None else detector
        self.detector = detector if law_lens is None else UndistortingDetector(detector, law_lens)
        self.faults = faults or CameraFaults(
            scenario.pixel_noise_px, scenario.drop_frames, scenario.latency_steps
        )
        self.timing = timing
        self.target_mocap = int(self.model.body(self.scene.target_body).mocapid[0])
        target_id = self.model.body(self.scene.target_body).id
        self.arm_bodies = np.array(
            [b for b in range(1, self.model.nbody) if b != target_id], dtype=int
        )
        self.target_quaternion: np.ndarray | None = None
        self.trajectory = self._place_trajectory()
        # Last, so that nothing above can fail with a GL context left open.
        self.renderer: EyeRenderer | DistortedRenderer = (
            DistortedRenderer(self.model, scenario.distortion, scenario.width, scenario.height, cam)
            if self.camera_lens.distorted
            else EyeRenderer(self.model, scenario.width, scenario.height, camera=cam)
        )

    # ------------------------------------------------------------------ set-up

    def _start(self, scenario: Scenario) -> np.ndarray:
        q0 = self.scene.home if scenario.q0 is None else np.asarray(scenario.q0, dtype=float)
        if len(q0) != self.scene.size:
            raise InvalidScenario(
                f"q0 has {len(q0)} values but scene {self.scene.name} controls "
                f"{self.scene.size} joints ({', '.join(self.scene.joints)})"
            )
        check_start_in_range(q0, self.limits, self.scene.joints)
        return q0

    def _reset_state(self) -> None:
        model, data = self.model, self.data
        reset_to_home(model, data, forward=False)
        self.robot.reset(data, self.q0)
        mujoco.mj_forward(model, data)
        if self.target_quaternion is not None:  # Set once the trajectory is placed.
            data.mocap_quat[self.target_mocap] = self.target_quaternion

    def _place_trajectory(self):
        """The scenario's trajectory, anchored at the camera's start pose
        (:func:`~qp_servo.loop.placement.place_target`)."""
        self._reset_state()
        rot, pos = self.robot.camera_pose(self.data)
        home = np.empty(9)
        mujoco.mju_quat2Mat(home, self.data.mocap_quat[self.target_mocap])
        depth = self.law.descriptor.desired_depth
        #: The drawn start pose (a scenario with ``start_pose``), else None.
        self.scenario, self.start_pose, self.start_draws = resolve_start_pose(
            self.scenario,
            self.target,
            self._truth_kinematics,
            self.q0,
            rot,
            pos,
            home.reshape(3, 3),
            self.intrinsics,
            depth,
        )
        placement = place_target(self.scenario, rot, pos, home.reshape(3, 3), depth)
        self.target_rotation = placement.rotation
        self.target_quaternion = placement.quaternion
        where = f"scene {self.scene.name}, scenario {self.scenario.name}"
        check_in_view(placement, self.target, rot, pos, self.intrinsics, where)
        return placement.trajectory

    def info(self, controller_name: str) -> RunInfo:
        """The run's constants, for recordings."""
        return RunInfo.of_law(
            self.law,
            controller_name,
            intrinsics=self.intrinsics,
            rate_hz=self.scenario.rate_hz,
            limits=self.limits,
            joint_names=tuple(self.robot.joint_names),
            target=self.target,
            target_rotation=self.target_rotation,
            scene=self.scene.name,
            robot=self.scene.robot,
            law_intrinsics=self.law_intrinsics,
        )

    def _truth_errors(self, rotation: np.ndarray, p_cam: np.ndarray) -> tuple[float, float]:
        """Ground truth (:func:`~qp_servo.loop.step_measures.truth_errors`)."""
        depth = self.law.descriptor.desired_depth
        return truth_errors(self.target, self.intrinsics, depth, rotation, p_cam)

    # ------------------------------------------------------------------ run

    def run(
        self,
        observers: Sequence[Callable[[StepRecord], None]] = (),
        keep_images: bool = False,
        progress: Callable[[int, int], None] | None = None,
        metrics: MetricsAccumulator | None = None,
    ) -> RunResult:
        """Run the episode; observers get every :class:`StepRecord`.

        Args:
            observers: Called with each step's record (e.g. a Rerun recorder).
            keep_images: Put the rendered image in the records (recording needs it).
            progress: Called with (step, total) after each step.
            metrics: The accumulator of the run's metrics (default: a new
                :class:`~qp_servo.metrics.MetricsAccumulator`).
        """
        sc = self.scenario
        model, data, robot = self.model, self.data, self.robot
        clock = time.perf_counter
        timing = self.timing
        self._reset_state()
        data.mocap_pos[self.target_mocap] = self.trajectory.position(0.0)
        mujoco.mj_forward(model, data)
        self.faults.reset(np.random.default_rng(sc.seed))
        self.detector.reset()  # A tracking detector starts from the full frame.
        self.law.reset()
        metrics = metrics or MetricsAccumulator(
            self.limits, sc.rate_hz, (self.intrinsics.width, self.intrinsics.height)
        )
        descriptor = self.law.descriptor
        desired_points = descriptor.image_points(self.law.s_star, self.law_intrinsics)
        steps = max(1, sc.n_steps)
        buffer = np.empty(self.renderer.shape, dtype=np.uint8)
        wall_start = clock()
        for k in range(steps):
            t = k * self.period
            t0 = clock()
            data.mocap_pos[self.target_mocap] = self.trajectory.position(t)
            mujoco.mj_kinematics(model, data)
            mujoco.mj_camlight(model, data)  # Camera poses: mj_kinematics skips them.
            t1 = clock()
            # mj_camlight ran above; a kept image (recording) is handed to another
            # thread, so it gets its own array, otherwise one buffer is reused.
            image = self.renderer.render(data, out=None if keep_images else buffer, camlight=False)
            t2 = clock()
            clean = self.detector(image)
            t3 = clock()
            q, qdot = robot.state(data)
            frame = self.faults.deliver(clean, q, t)
            if frame is None:  # Dropped, or the delayed camera's first frames.
                obs = Observation(time_s=t, q=q, qdot=qdot, detection=None, new_frame=False)
            else:
                detection, image_q, image_t = frame
                obs = Observation(image_t, q, qdot, detection, image_q=image_q, now_s=t)
            t4 = clock()
            command = self.law.compute(obs)
            t5 = clock()
            qdot_cmd = np.asarray(command.qdot, dtype=float)

            rot, pos = robot.camera_pose(data)
            p_cam = world_to_camera(data.mocap_pos[self.target_mocap], rot, pos)
            center_err, depth_err = self._truth_errors(rot.T @ self.target_rotation, p_cam)
            mae, points, error = self._descriptor_view(clean, frame, command)
            record = StepRecord(
                step=k,
                time_s=t,
                image=image if keep_images else None,
                detected=clean is not None,
                image_points=points,
                desired_image_points=desired_points,
                error=error,
                mae_px=mae,
                center_error_px=center_err,
                depth_error_m=depth_err,
                q=q,
                qdot=qdot,
                qdot_cmd=qdot_cmd,
                law_time_us=(t5 - t4) * 1e6,
                solver_status=command.status,
                target_position=data.mocap_pos[self.target_mocap].copy(),
                camera_rotation=rot,
                camera_position=pos,
                body_positions=data.xpos[self.arm_bodies].copy(),
                body_quaternions=data.xquat[self.arm_bodies].copy(),
                observation=obs,
                diagnostics=command.diagnostics,
            )
            metrics(record)
            for observer in observers:
                observer(record)
            t6 = clock()
            if not np.all(np.isfinite(qdot_cmd)):
                qdot_cmd = np.zeros_like(qdot_cmd)  # Never feed NaN to the robot.
            robot.apply(data, qdot_cmd, self.period)
            if timing is not None:
                t7 = clock()
                for stage, seconds in zip(
                    STAGES, (t1 - t0, t2 - t1, t3 - t2, t5 - t4, t6 - t5, t7 - t6), strict=True
                ):
                    timing(stage, seconds)
            if progress is not None:
                progress(k + 1, steps)

        summary = metrics.summary()
        summary["wall_time_s"] = clock() - wall_start
        return RunResult(summary, metrics.series())

    def _descriptor_view(self, clean, frame, command):
        """MAE (px), overlay points and feature error of the law's descriptor on the
        clean image (:func:`~qp_servo.loop.step_measures.descriptor_view`), in the law's
        pixels (the detections are); the law's own features are reused when it measured
        them from this very detection."""
        reuse = frame is not None and frame[0] is clean
        return descriptor_view(self.law, self.law_intrinsics, clean, command, reuse)

    def close(self) -> None:
        """Release the renderer's OpenGL context."""
        self.renderer.close()

    def __enter__(self) -> ClosedLoop:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


#: The largest start coordinate accepted (rad or m), for joints without limits too: a
#: larger one is an input error (MuJoCo warns and the pose loses all precision).
MAX_ABS_Q0 = 1e4


def check_start_in_range(q0: np.ndarray, limits: ArmLimits, joints: Sequence[str]) -> None:
    """Refuse a start pose that is not finite or lies outside the joints' ranges.

    Raises:
        InvalidScenario: One line naming the first joint and its range.
    """
    q0 = np.asarray(q0, dtype=float)
    bad = ~(np.abs(q0) <= MAX_ABS_Q0)
    if bad.any():
        j = int(np.flatnonzero(bad)[0])
        raise InvalidScenario(
            f"q0 of joint {joints[j]} is {q0[j]:.6g}: not a finite number of at most "
            f"{MAX_ABS_Q0:g} (rad or m)"
        )
    tol = 1e-9
    outside = (q0 < limits.q_min - tol) | (q0 > limits.q_max + tol)
    if outside.any():
        j = int(np.flatnonzero(outside)[0])
        raise InvalidScenario(
            f"q0 of joint {joints[j]} is {q0[j]:.6g}, outside its range "
            f"[{limits.q_min[j]:.6g}, {limits.q_max[j]:.6g}]"
        )


def _resolve_scene(scene: Scene | str | None, scenario: Scenario, robot: str) -> Scene:
    """The scene of a run; a scenario written for one scene runs on that scene only."""
    if isinstance(scene, Scene):
        loaded = scene
    else:
        name = scene_name(scene, scenario.scene, robot, scenario.target)
        loaded = load_scene(name, robot=robot)
    if scenario.scene is not None:
        wanted = scene_path(scenario.scene).resolve()
        if wanted != loaded.path.resolve() or loaded.robot != "arm":
            raise InvalidScenario(
                f"scenario {scenario.name} is written for scene {scenario.scene} (its q0 and "
                f"target path are that robot's), not {loaded.name}"
            )
    return loaded
