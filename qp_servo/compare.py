"""Running controllers on a scenario, one or several side by side.

:func:`run_controller` runs one preset and returns its metrics (the keys other tools
read, see :data:`METRIC_KEYS`) and per-step series. :func:`compare` runs several
presets on the same scenario, in parallel processes where cores allow (each process
renders with its own OpenGL context), and writes ``metrics.json``,
``comparison.png`` and, unless disabled, one ``comparison.rrd`` with every
controller side by side.
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path

from .controllers.presets import make_factory
from .figure import plot_comparison
from .metrics import MetricsAccumulator
from .progress import Progress
from .scenario import Scenario
from .sim import ClosedLoop, RunResult
from .table import format_table

#: Metric keys of a run's JSON, in order (others read them by these names).
METRIC_KEYS = (
    "controller",
    "descriptor",
    "law",
    "trajectory",
    "seed",
    "duration_s",
    "rate_hz",
    "steps",
    "mae_px",
    "mae_px_steady",
    "center_error_px",
    "center_error_px_steady",
    "depth_error_m",
    "depth_error_m_steady",
    "jitter_rad_s2",
    "chatter_hz",
    "settling_time_s",
    "joint_limit_violations",
    "velocity_limit_violations",
    "target_lost_steps",
    "solver_failures",
    "step_time_us_median",
    "step_time_us_p99",
    "wall_time_s",
)


#: The controllers of the reference comparison (``qp-servo compare`` without
#: ``--controllers``): the paper's three laws, the QP and the QP on the paper's triangle.
DEFAULT_CONTROLLERS = ("paper-a", "paper-b", "paper-c", "qp", "qp-triangle")


@dataclass(frozen=True)
class ControllerSpec:
    """A preset and its overrides: descriptor, gain and law options."""

    name: str
    descriptor: str | None = None
    gain: float | None = None
    options: tuple[tuple[str, object], ...] = ()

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
        from .scene import load_scene, scene_name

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
    observers_factory: Callable[[ClosedLoop], Sequence] | None = None,
    progress: Callable[[int, int], None] | None = None,
    keep_images: bool = False,
    scene: SceneSpec | None = None,
    metrics_factory: Callable[[ClosedLoop], MetricsAccumulator] | None = None,
) -> RunResult:
    """Run one controller on a scenario and return metrics (with run metadata) and series.

    Args:
        spec: The controller.
        scenario: The scenario.
        observers_factory: Builds step observers once the loop exists (e.g. a recorder).
        progress: Called with (step, total).
        keep_images: Pass images to the observers.
        scene: The scene (default: the scenario's, else the Puma's sphere scene).
        metrics_factory: Builds the run's metrics accumulator once the loop exists
            (default: :class:`~qp_servo.metrics.MetricsAccumulator`).
    """
    scene = scene or SceneSpec()
    loop = ClosedLoop(
        scenario, spec.factory(), scene.load(scenario), velocity_limit=scene.velocity_limit
    )
    with loop:
        observers = list(observers_factory(loop)) if observers_factory else []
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
        "descriptor": loop.controller.descriptor.name,
        "law": loop.controller.law,
        "trajectory": scenario.trajectory,
        "seed": scenario.seed,
        "duration_s": scenario.duration_s,
        "rate_hz": scenario.rate_hz,
        "scenario": scenario.name,
        "scene": loop.scene.name,
        "robot": loop.scene.robot,
        "kinematic": scenario.kinematic,
        "pixel_noise_px": scenario.pixel_noise_px,
        "latency_steps": scenario.latency_steps,
        "drop_frames": scenario.drop_frames,
        "gain": loop.controller.gain,
    }
    if hasattr(loop.controller, "solver"):
        meta["solver"] = loop.controller.solver
    metrics = meta | result.metrics
    ordered = {k: metrics[k] for k in METRIC_KEYS} | {
        k: v for k, v in metrics.items() if k not in METRIC_KEYS
    }
    return RunResult(ordered, result.series)


def recorder_factory(stream, name: str, prefix: str = "", image_every: int = 1):
    """Observers factory for :func:`run_controller`: one Rerun recorder on ``stream``."""
    from .recording import Recorder

    def build(loop: ClosedLoop) -> list:
        info = loop.info(name)
        return [
            Recorder(
                stream, info, loop.model, loop.arm_bodies, prefix=prefix, image_every=image_every
            )
        ]

    return build


def balanced_workers(tasks: int, cores: int) -> int:
    r"""Worker processes that finish ``tasks`` runs of equal length soonest on ``cores``.

    With :math:`w` workers the runs go in waves of :math:`w`; a wave of :math:`k`
    runs takes :math:`\max(1, k / C)` run-times on :math:`C` cores (more runs than
    cores share them). The makespan
    :math:`(\lceil n/w \rceil - 1)\max(1, w/C) + \max(1, k_{last}/C)` is minimised
    over :math:`C \le w \le n` (the fewest workers on a tie). Five runs on two cores:
    three workers (waves of 3 and 2: 2.5 run-times), not two (2, 2, 1: 3 run-times).
    """
    tasks, cores = max(1, int(tasks)), max(1, int(cores))
    if tasks <= cores:
        return tasks

    def makespan(w: int) -> float:
        waves = -(-tasks // w)
        last = tasks - w * (waves - 1)
        return (waves - 1) * max(1.0, w / cores) + max(1.0, last / cores)

    return min(range(cores, tasks + 1), key=lambda w: (makespan(w), w))


def worker_count(tasks: int, cores: int, workers: int | None = None) -> int:
    """The worker processes of ``tasks`` runs on ``cores``: ``workers`` if given (at
    most one per run), else :func:`balanced_workers`.

    Raises:
        ValueError: If ``workers`` is given and below 1.
    """
    if workers is None:
        return balanced_workers(tasks, cores)
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    return min(max(1, int(tasks)), int(workers))


def _worker(
    spec: ControllerSpec,
    scenario: Scenario,
    rrd_part: str | None,
    image_every: int,
    scene: SceneSpec | None = None,
):
    """One controller in a worker process; its recording goes to its own part file."""
    if rrd_part is None:
        result = run_controller(spec, scenario, scene=scene)
    else:
        from .recording import close_stream, open_stream

        stream = open_stream("qp_servo", rrd=rrd_part)
        try:
            observers = recorder_factory(stream, spec.name, spec.name, image_every)
            result = run_controller(spec, scenario, observers, keep_images=True, scene=scene)
        finally:
            close_stream(stream)
    return result.metrics, result.series


def compare(
    specs: Sequence[ControllerSpec],
    scenario: Scenario,
    out_dir: Path,
    record: bool = True,
    jobs: int | None = None,
    image_every: int = 1,
    show_progress: bool = True,
    scene: SceneSpec | None = None,
    workers: int | None = None,
) -> list[RunResult]:
    """Run controllers on one scenario; write metrics.json, comparison.png, .rrd.

    Args:
        specs: The controllers.
        scenario: The scenario they all run.
        out_dir: Where the outputs go (:data:`OUTPUTS`; earlier ones are removed).
        record: Write ``comparison.rrd`` (every controller side by side).
        jobs: Cores to use (default: all). The runs go to as many spawned worker
            processes as balance them over those cores (:func:`balanced_workers`:
            five runs on two cores take three workers); ``jobs=1`` runs them one
            after the other, in one worker.
        image_every: Record the camera image every this many steps.
        show_progress: Print a progress line per finished run.
        scene: The scene (default: the scenario's, else the Puma's sphere scene).
        workers: Worker processes, instead of :func:`balanced_workers` of ``jobs``.

    Returns the runs in the order of ``specs``.
    """
    # Checked before anything in out_dir is removed.
    workers = worker_count(len(specs), max(1, jobs or os.cpu_count() or 1), workers)
    out_dir.mkdir(parents=True, exist_ok=True)
    for name in OUTPUTS:
        (out_dir / name).unlink(missing_ok=True)
    for stale in out_dir.glob(".part-*.rrd"):
        stale.unlink()
    parts = [str(out_dir / f".part-{s.name}.rrd") if record else None for s in specs]
    results: dict[int, RunResult] = {}
    bar = Progress(len(specs), "controllers", enabled=show_progress)
    bar(0)  # A line at once: the first controller takes a while.
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
        futures = {
            pool.submit(_worker, spec, scenario, part, image_every, scene): i
            for i, (spec, part) in enumerate(zip(specs, parts, strict=True))
        }
        for future in as_completed(futures):
            index = futures[future]
            metrics, series = future.result()
            results[index] = RunResult(metrics, series)
            bar.advance(f"{specs[index].name} done")
        bar.close()
        runs = [results[i] for i in range(len(specs))]
        payload = {"scenario": scenario.to_dict(), "runs": [r.metrics for r in runs]}
        (out_dir / "metrics.json").write_text(json.dumps(payload, indent=2) + "\n")
        # A worker draws the figure while this process merges the recordings: they
        # take about as long each (0.4 to 0.8 s), so they overlap.
        figure = pool.submit(plot_comparison, runs, out_dir / "comparison.png", scenario)
        if record:
            from .recording import merge_recordings

            merge_recordings(
                [p for p in parts if p],
                str(out_dir / "comparison.rrd"),
                "qp_servo",
                joint_names=(scene or SceneSpec()).load(scenario).joints,
            )
            for part in parts:
                if part:
                    Path(part).unlink(missing_ok=True)
        figure.result()
    return runs


def print_table(runs: Sequence[dict], fmt: str = "text", file=None) -> None:
    """Print the comparison table of run metrics (:func:`qp_servo.table.format_table`)."""
    print(format_table(runs, fmt), file=file or sys.stdout)


#: What :func:`compare` writes into its folder: removed first, so that a folder never
#: mixes the outputs of two comparisons (e.g. an old ``comparison.rrd`` beside new
#: metrics after ``--no-rrd``).
OUTPUTS = ("metrics.json", "comparison.png", "comparison.rrd")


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
    from .scenario import load_scenario

    spec = controller if isinstance(controller, ControllerSpec) else ControllerSpec(controller)
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    sc = sc.with_overrides(**overrides)
    scene_spec = scene if isinstance(scene, SceneSpec) else SceneSpec(scene, robot)
    return run_controller(spec, sc, progress=progress, scene=scene_spec)
