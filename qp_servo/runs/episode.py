"""One episode: a controller on a scenario and scene, by name (the library's front door).

:func:`run_episode` and :func:`run_controller` run one preset and return its metrics
(the keys other tools read, :data:`qp_servo.metrics.METRIC_KEYS`) and per-step series;
:func:`run_recorded` does it with a Rerun recording in its own file (the task of a
worker process). :class:`ControllerSpec` and :class:`SceneSpec` say which controller
and scene, picklably. Several controllers side by side: :mod:`.compare`.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..laws.presets import make_factory
from ..loop.simulated_loop import RunResult, SimulatedLoop
from ..metrics import METRIC_KEYS, MetricsAccumulator
from ..recording import Recorder, close_stream, open_stream
from ..scenario import Scenario, load_scenario
from ..scene.contract import load_scene, scene_name
from .outcome import OutcomeWitness


@dataclass(frozen=True)
class ControllerSpec:
    """A preset and its overrides: descriptor, gain and law settings (``options``: a
    mapping or ``(key, value)`` pairs of the law's settings, checked with them when the
    factory is made). Picklable, for worker processes.

    Example: ``ControllerSpec("qp", options={"smoothness": 100.0})``.
    """

    name: str
    descriptor: str | None = None
    gain: float | None = None
    options: tuple[tuple[str, object], ...] = ()

    def __post_init__(self) -> None:
        options = self.options
        items = options.items() if isinstance(options, Mapping) else options
        object.__setattr__(self, "options", tuple((str(k), v) for k, v in items))

    def factory(self):
        return make_factory(self.name, self.descriptor, self.gain, **dict(self.options))


@dataclass(frozen=True)
class SceneSpec:
    """Which scene a run uses (picklable, for worker processes): a built-in name or an
    MJCF path (None: the scenario's, else the robot's default), the robot kind, and
    the contract's overrides (see :func:`qp_servo.scene.load_scene`)."""

    name: str | None = None
    robot: str = "arm"
    joints: tuple[str, ...] | None = None
    camera: str = "eye"
    target_body: str = "target"
    velocity_limit: float | None = None

    def load(self, scenario: Scenario):
        """The :class:`~qp_servo.scene.Scene` for ``scenario``."""
        return load_scene(
            scene_name(self.name, scenario.scene, self.robot, scenario.target),
            robot=self.robot,
            joints=self.joints,
            camera=self.camera,
            target_body=self.target_body,
        )


def run_controller(
    spec: ControllerSpec,
    scenario: Scenario,
    observers_factory: Callable[[SimulatedLoop], Sequence] | None = None,
    progress: Callable[[int, int], None] | None = None,
    keep_images: bool = False,
    scene: SceneSpec | None = None,
    metrics_factory: Callable[[SimulatedLoop], MetricsAccumulator] | None = None,
) -> RunResult:
    """Run one controller on a scenario and return metrics (with run metadata) and series.

    Args:
        spec: The controller.
        scenario: The scenario.
        observers_factory: Builds step observers once the loop exists (e.g. a recorder).
        progress: Called with (step, total).
        keep_images: Pass images to the observers.
        scene: The scene (default: the scenario's, else its target kind's for the robot).
        metrics_factory: Builds the run's metrics accumulator once the loop exists
            (default: :class:`~qp_servo.metrics.MetricsAccumulator`).
    """
    scene = scene or SceneSpec()
    loop = SimulatedLoop(
        scenario, spec.factory(), scene.load(scenario), velocity_limit=scene.velocity_limit
    )
    with loop:
        observers = list(observers_factory(loop)) if observers_factory else []
        witness = OutcomeWitness(
            loop.target,
            loop.intrinsics,
            loop.limits,
            loop.target_rotation,
            loop.law.descriptor.desired_depth,
        )
        observers.append(witness)
        try:
            metrics = metrics_factory(loop) if metrics_factory else None
            result = loop.run(
                observers=observers, keep_images=keep_images, progress=progress, metrics=metrics
            )
        finally:
            for observer in observers:
                close = getattr(observer, "close", None)
                if close is not None:
                    close()
    meta = {
        "controller": spec.name,
        "descriptor": loop.law.descriptor.name,
        "law": loop.law.name,
        "trajectory": scenario.trajectory,
        "seed": scenario.seed,
        "duration_s": scenario.duration_s,
        "rate_hz": scenario.rate_hz,
        "scenario": scenario.name,
        "scene": loop.scene.name,
        "robot": loop.scene.robot,
        "target": loop.target.kind,
        "kinematic": scenario.kinematic,
        "vision": scenario.vision,
        "pixel_noise_px": scenario.pixel_noise_px,
        "latency_steps": scenario.latency_steps,
        "drop_frames": scenario.drop_frames,
    } | loop.law.metadata()
    if loop.start_pose is not None:  # A drawn start pose (qp_servo.start_poses).
        meta |= loop.start_pose.metadata() | {"start_draws": loop.start_draws}
    metrics = meta | result.metrics
    metrics |= witness.summary(metrics)
    ordered = {k: metrics[k] for k in METRIC_KEYS} | {
        k: v for k, v in metrics.items() if k not in METRIC_KEYS
    }
    return RunResult(ordered, result.series)


def recorder_factory(stream, name: str, prefix: str = "", image_every: int | None = None):
    """Observers factory for :func:`run_controller`: one Rerun recorder on ``stream``
    (``image_every``: as :class:`~qp_servo.recording.Recorder`'s)."""

    def build(loop: SimulatedLoop) -> list:
        info = loop.info(name)
        return [
            Recorder(
                stream, info, loop.model, loop.arm_bodies, prefix=prefix, image_every=image_every
            )
        ]

    return build


def run_recorded(
    spec: ControllerSpec,
    scenario: Scenario,
    rrd: str | os.PathLike | None,
    image_every: int | None = None,
    scene: SceneSpec | None = None,
    prefix: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> RunResult:
    """Run one controller with its Rerun recording in its own file: the task of a
    worker process (:mod:`qp_servo.runs.pool`).

    Each parallel run writes its own ``.rrd`` (a comparison's part files, a sweep's
    recorded cells), so no two processes share a stream;
    :func:`qp_servo.recording.merge_recordings` joins them.

    Args:
        spec: The controller.
        scenario: The scenario.
        rrd: The recording's file (its folder is created); None: no recording.
        image_every: Record the camera image every this many steps; None: at most
            :data:`~qp_servo.recording.FILE_IMAGE_RATE_HZ` per simulated second.
        scene: The scene (default: the scenario's, else its target kind's for the robot).
        prefix: The run's entity-path prefix (default: the preset's name; ``""``:
            at the root).
        progress: Called with (step, total) after each step.
    """
    if rrd is None:
        return run_controller(spec, scenario, progress=progress, scene=scene)
    Path(rrd).parent.mkdir(parents=True, exist_ok=True)
    stream = open_stream("qp_servo", rrd=str(rrd))
    try:
        observers = recorder_factory(
            stream, spec.name, spec.name if prefix is None else prefix, image_every
        )
        return run_controller(
            spec, scenario, observers, progress=progress, keep_images=True, scene=scene
        )
    finally:
        close_stream(stream)


def run_episode(
    controller: str | ControllerSpec = "qp",
    scenario: str | Scenario = "circle",
    scene: str | SceneSpec | None = None,
    *,
    robot: str = "arm",
    progress: Callable[[int, int], None] | None = None,
    **overrides,
) -> RunResult:
    """Run one episode and return its metrics and series: the library's front door.

    Args:
        controller: A preset name (``qp``, ``paper-a``...) or a :class:`ControllerSpec`.
        scenario: A scenario name, TOML path or :class:`~qp_servo.scenario.Scenario`.
        scene: A built-in scene name, an MJCF path or a :class:`SceneSpec` (None: the
            scenario's scene, else the robot's default).
        robot: ``arm`` or ``free-camera`` (when ``scene`` is not a SceneSpec).
        progress: Called with (step, total).
        **overrides: Scenario fields to replace (``duration_s=5``, ``kinematic=True``).

    Example::

        result = qp_servo.run_episode("qp", "circle", "panda_sphere", duration_s=6)
        result.metrics["center_error_px_steady"]
    """
    spec = controller if isinstance(controller, ControllerSpec) else ControllerSpec(controller)
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    sc = sc.with_overrides(**overrides)
    scene_spec = scene if isinstance(scene, SceneSpec) else SceneSpec(scene, robot)
    return run_controller(spec, sc, progress=progress, scene=scene_spec)
