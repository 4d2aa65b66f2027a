r"""The closed loop: physics, render, detect, features, law, command.

One control step :math:`k` at :math:`t_k = kT` (:math:`T = 1/\text{rate}`):

1. the target sphere (a mocap body) is placed at its trajectory position;
2. the eye camera renders an RGB image of the current state;
3. the sphere is detected (OpenCV); frames may be dropped (``drop_frames``), pixel
   noise may be added (``pixel_noise_px``) and the detection may reach the law
   ``latency_steps`` steps late;
4. the law computes a joint velocity command from the detection and the measured
   joints only (never the ground truth);
5. the command goes to the velocity servos and the physics runs for :math:`T` at
   its own 2 ms step, or, with ``kinematic``, :math:`q` is integrated exactly,
   :math:`q_{k+1} = q_k + T \dot q_{cmd}`.

Ground truth (the sphere's true pose in the camera frame) is read only for the
metrics and recordings. Everything random draws from one seeded generator, so a
run is deterministic for its seed.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from .arm import JOINT_NAMES, ArmLimits, joint_ids
from .camera import CameraIntrinsics, optical_pose, sphere_image, world_to_camera
from .controllers.base import Controller, Observation
from .exceptions import GeometryError
from .metrics import MetricsAccumulator
from .rendering import EyeRenderer
from .scenario import Scenario
from .scenes import load_model
from .step_record import RunInfo, StepRecord
from .vision import detect_sphere, with_pixel_noise

#: Builds a controller for a model, camera and arm limits.
ControllerFactory = Callable[[mujoco.MjModel, CameraIntrinsics, ArmLimits, float], Controller]


@dataclass
class RunResult:
    """A finished run: its metrics (JSON-ready) and per-step series."""

    metrics: dict
    series: dict[str, list[float]] = field(default_factory=dict)


class ClosedLoop:
    """A simulated episode of one controller on one scenario.

    Args:
        scenario: Start configuration, trajectory, duration, rate, noise...
        controller_factory: Builds the law (it gets its own kinematic model copy).
        scene: Scene name or MJCF path.
    """

    def __init__(
        self,
        scenario: Scenario,
        controller_factory: ControllerFactory,
        scene: str = "sphere_tracking",
    ) -> None:
        self.scenario = scenario
        self.model = load_model(scene)
        cam_id = self.model.camera("eye").id
        self.model.cam_fovy[cam_id] = scenario.fovy_deg
        self.data = mujoco.MjData(self.model)
        self.joint_ids = joint_ids(self.model)
        self.qpos_adr = self.model.jnt_qposadr[self.joint_ids]
        self.dof_adr = self.model.jnt_dofadr[self.joint_ids]
        self.limits = ArmLimits.from_model(self.model)
        self.intrinsics = CameraIntrinsics.from_model(
            self.model, "eye", scenario.width, scenario.height
        )
        self.period = scenario.dt
        # The law gets its own model of the arm alone: it cannot see the target body.
        self.controller = controller_factory(
            load_model("puma560"), self.intrinsics, self.limits, self.period
        )
        self.trajectory = scenario.build_trajectory()
        self.substeps = max(1, round(self.period / self.model.opt.timestep))
        self.target_mocap = self.model.body("target").mocapid[0]
        self.sphere_radius = float(self.model.geom("target_sphere").size[0])
        self.arm_bodies = np.array([self.model.body(f"link{i}").id for i in range(1, 7)], dtype=int)
        # Last, so that nothing above can fail with a GL context left open.
        self.renderer = EyeRenderer(self.model, scenario.width, scenario.height)

    def info(self, controller_name: str) -> RunInfo:
        """The run's constants, for recordings."""
        d = self.controller.descriptor
        return RunInfo(
            controller=controller_name,
            descriptor=d.name,
            law=self.controller.law,
            intrinsics=self.intrinsics,
            rate_hz=self.scenario.rate_hz,
            q_min=self.limits.q_min,
            q_max=self.limits.q_max,
            qdot_max=self.limits.qdot_max,
            joint_names=JOINT_NAMES,
            feature_names=d.feature_names,
        )

    def _ground_truth(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        rot, pos = optical_pose(self.model, self.data)
        target = self.data.mocap_pos[self.target_mocap].copy()
        return world_to_camera(target, rot, pos), rot, pos

    def _truth_errors(self, p_cam: np.ndarray) -> tuple[float, float]:
        """Exact image-centre error (px) and depth error (m) of the true sphere."""
        depth_error = abs(float(p_cam[2]) - self.controller.descriptor.desired_depth)
        try:
            centre = sphere_image(p_cam, self.sphere_radius, self.intrinsics).center
        except GeometryError:
            return float("nan"), depth_error
        return float(np.linalg.norm(centre - self.intrinsics.principal_point)), depth_error

    def run(
        self,
        observers: Sequence[Callable[[StepRecord], None]] = (),
        keep_images: bool = False,
        progress: Callable[[int, int], None] | None = None,
    ) -> RunResult:
        """Run the episode; observers get every :class:`StepRecord`.

        Args:
            observers: Called with each step's record (e.g. a Rerun recorder).
            keep_images: Put the rendered image in the records (recording needs it).
            progress: Called with (step, total) after each step.
        """
        sc = self.scenario
        model, data = self.model, self.data
        rng = np.random.default_rng(sc.seed)
        noise_rng, drop_rng = rng.spawn(2)
        mujoco.mj_resetData(model, data)
        data.qpos[self.qpos_adr] = sc.q0
        data.mocap_pos[self.target_mocap] = self.trajectory.position(0.0)
        mujoco.mj_forward(model, data)
        self.controller.reset()
        metrics = MetricsAccumulator(self.limits, sc.rate_hz)
        descriptor = self.controller.descriptor
        desired_points = descriptor.image_points(self.controller.s_star, self.intrinsics)
        pending: deque = deque()
        steps = max(1, sc.n_steps)
        wall_start = time.perf_counter()
        for k in range(steps):
            t = k * self.period
            data.mocap_pos[self.target_mocap] = self.trajectory.position(t)
            mujoco.mj_kinematics(model, data)
            mujoco.mj_camlight(model, data)  # Camera poses: mj_kinematics skips them.
            image = self.renderer.render(data)
            clean = detect_sphere(image)
            q = data.qpos[self.qpos_adr].copy()
            qdot = data.qvel[self.dof_adr].copy()
            # A dropped frame never reaches the law; a delivered one may be late.
            dropped = sc.drop_frames > 0.0 and drop_rng.random() < sc.drop_frames
            seen = clean
            if seen is not None and sc.pixel_noise_px > 0.0:
                seen = with_pixel_noise(seen, sc.pixel_noise_px, noise_rng)
            pending.append(None if dropped else (seen, q, t))
            frame = pending.popleft() if len(pending) > sc.latency_steps else None
            if frame is None:  # Dropped, or the delayed camera's first frames.
                obs = Observation(time_s=t, q=q, qdot=qdot, detection=None, new_frame=False)
            else:
                detection, image_q, image_t = frame
                obs = Observation(image_t, q, qdot, detection, image_q=image_q, now_s=t)
            t0 = time.perf_counter_ns()
            command = self.controller.compute(obs)
            law_us = (time.perf_counter_ns() - t0) / 1000.0
            qdot_cmd = np.asarray(command.qdot, dtype=float)

            p_cam, rot, pos = self._ground_truth()
            center_err, depth_err = self._truth_errors(p_cam)
            mae = float("nan")
            points = None
            if clean is not None and not clean.truncated:
                try:
                    mae = float(
                        np.mean(np.abs(descriptor.pixel_error(clean.ellipse, self.intrinsics)))
                    )
                    s = descriptor.features(clean, self.intrinsics)
                    points = descriptor.image_points(s, self.intrinsics)
                except GeometryError:
                    pass
            record = StepRecord(
                step=k,
                time_s=t,
                image=image if keep_images else None,
                detected=clean is not None,
                image_points=points,
                desired_image_points=desired_points,
                error=None if points is None else s - self.controller.s_star,
                mae_px=mae,
                center_error_px=center_err,
                depth_error_m=depth_err,
                q=q,
                qdot=qdot,
                qdot_cmd=qdot_cmd,
                law_time_us=law_us,
                solver_status=command.status,
                target_position=data.mocap_pos[self.target_mocap].copy(),
                camera_rotation=rot,
                camera_position=pos,
                body_positions=data.xpos[self.arm_bodies].copy(),
                body_quaternions=data.xquat[self.arm_bodies].copy(),
            )
            metrics(record)
            for observer in observers:
                observer(record)

            self._advance(qdot_cmd, t)
            if progress is not None:
                progress(k + 1, steps)

        summary = metrics.summary()
        summary["wall_time_s"] = time.perf_counter() - wall_start
        return RunResult(summary, metrics.series())

    def _advance(self, qdot_cmd: np.ndarray, t: float) -> None:
        """Apply the command for one control period."""
        model, data = self.model, self.data
        if not np.all(np.isfinite(qdot_cmd)):
            qdot_cmd = np.zeros_like(qdot_cmd)  # Never feed NaN to the servos.
        if self.scenario.kinematic:
            data.qpos[self.qpos_adr] += self.period * qdot_cmd
            data.qvel[self.dof_adr] = qdot_cmd
            data.time = t + self.period
            return
        data.ctrl[:] = qdot_cmd
        for _ in range(self.substeps):
            mujoco.mj_step(model, data)

    def close(self) -> None:
        """Release the renderer's OpenGL context."""
        self.renderer.close()

    def __enter__(self) -> ClosedLoop:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
