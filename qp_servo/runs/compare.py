"""TODO."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path

from ..loop.closed_loop import RunResult
from ..outputs.figure import plot_comparison
from ..outputs.progress import Progress
from ..scenario import Scenario
from .episode import ControllerSpec, SceneSpec, recorder_factory, run_controller
from .pool import worker_count

#: The controllers of the reference comparison (``qp-servo compare`` without
#: ``--controllers``): the paper's three laws, the QP and the QP on the paper's triangle.
DEFAULT_CONTROLLERS = ("paper-a", "paper-b", "paper-c", "qp", "qp-triangle")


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
        from ..recording import close_stream, open_stream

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
            from ..recording import merge_recordings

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


#: What :func:`compare` writes into its folder: removed first, so that a folder never
#: mixes the outputs of two comparisons (e.g. an old ``comparison.rrd`` beside new
#: metrics after ``--no-rrd``).
OUTPUTS = ("metrics.json", "comparison.png", "comparison.rrd")
