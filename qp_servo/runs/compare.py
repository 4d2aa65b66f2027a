"""Several controllers on one scenario, side by side: :func:`compare`."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from ..exceptions import InvalidController
from ..json_files import write_json
from ..loop.simulated_loop import RunResult
from ..outputs.figure import plot_comparison
from ..outputs.progress import Progress
from ..recording import merge_recordings
from ..scenario import Scenario, load_scenario
from .episode import ControllerSpec, SceneSpec, run_recorded
from .pool import EpisodePool, report_count, worker_count

#: The controllers of the reference comparison (``qp-servo compare`` without
#: ``--controllers``): the paper's three laws, the QP and the QP on the paper's triangle.
DEFAULT_CONTROLLERS = ("paper-a", "paper-b", "paper-c", "qp", "qp-triangle")

#: Seconds between two updates of the progress while the runs go (their steps).
PROGRESS_TICK_S = 0.5


def run_part(
    slot: int,
    spec: ControllerSpec,
    scenario: Scenario,
    rrd: str | None,
    image_every: int | None,
    scene: SceneSpec | None,
) -> RunResult:
    """The task of compare's worker processes: :func:`~.episode.run_recorded`, its
    steps reported in counter ``slot`` of the pool (:func:`~.pool.report_count`)."""
    return run_recorded(
        spec, scenario, rrd, image_every, scene, progress=lambda k, n: report_count(slot, k)
    )


def compare(
    specs: Sequence[ControllerSpec | str],
    scenario: Scenario | str,
    out_dir: str | Path,
    record: bool = True,
    jobs: int | None = None,
    image_every: int | None = None,
    show_progress: bool = True,
    scene: SceneSpec | None = None,
    workers: int | None = None,
) -> list[RunResult]:
    """Run controllers on one scenario; write metrics.json, comparison.png, .rrd.

    Args:
        specs: The controllers (preset names or specs), each name once: a run's
            recording lives under its name.
        scenario: The scenario they all run (a name, a TOML path or a Scenario).
        out_dir: Where the outputs go (:data:`OUTPUTS`; earlier ones are removed). Its
            ``metrics.json`` says whether the comparison is :data:`COMPLETE`.
        record: Write ``comparison.rrd`` (every controller side by side).
        jobs: Cores to use (default: all). The runs go to as many spawned worker
            processes as balance them over those cores (:func:`balanced_workers`:
            five runs on two cores take three workers); ``jobs=1`` runs them one
            after the other, in one worker.
        image_every: Record the camera image every this many steps; None: at most
            :data:`~qp_servo.recording.FILE_IMAGE_RATE_HZ` per simulated second.
        show_progress: Show the progress: the steps of the runs, and the runs done.
        scene: The scene (default: the scenario's, else its target kind's for the robot).
        workers: Worker processes, instead of :func:`balanced_workers` of ``jobs``.

    Returns the runs in the order of ``specs``.
    """
    # Checked before anything in out_dir is removed.
    specs = [s if isinstance(s, ControllerSpec) else ControllerSpec(s) for s in specs]
    names = [s.name for s in specs]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InvalidController(
            f"compare runs {twice[0]} twice: each controller once (its recording and "
            "its row are under its name)"
        )
    scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    out_dir = Path(out_dir)
    workers = worker_count(len(specs), max(1, jobs or os.cpu_count() or 1), workers)
    out_dir.mkdir(parents=True, exist_ok=True)
    for name in OUTPUTS:
        (out_dir / name).unlink(missing_ok=True)
    for stale in out_dir.glob(".part-*.rrd"):
        stale.unlink()
    parts = [str(out_dir / f".part-{s.name}.rrd") if record else None for s in specs]
    tasks = [
        (i, spec, scenario, part, image_every, scene)
        for i, (spec, part) in enumerate(zip(specs, parts, strict=True))
    ]
    results: dict[int, RunResult] = {}
    steps = max(1, scenario.n_steps)
    bar = Progress(len(specs) * steps, "steps", enabled=show_progress)

    def show(counts) -> None:
        # A run's last step counts once its result is back (the bar ends with the runs).
        done = sum(steps if i in results else min(c, steps - 1) for i, c in enumerate(counts))
        started = done or results
        bar.update(
            done,
            f"{len(results)}/{len(specs)} controllers done"
            if started
            else f"starting {workers} worker process(es) and their runs",
        )

    show([0] * len(specs))  # A line at once: the first steps take a while.
    try:
        with EpisodePool(workers, counters=len(specs)) as pool:
            for index, result in pool.imap_unordered(
                run_part, tasks, tick=show, tick_s=PROGRESS_TICK_S
            ):
                results[index] = result
            show([steps] * len(specs))
            bar.close()
            runs = [results[i] for i in range(len(specs))]
            wanted = [n for n in OUTPUTS if record or n != RECORDING]
            payload = {
                "status": INCOMPLETE,
                "outputs": ["metrics.json"],
                "scenario": scenario.to_dict(),
                "runs": [r.metrics for r in runs],
            }
            write_json(out_dir / "metrics.json", payload)  # The runs are safe now.
            # A worker draws the figure while this process merges the recordings: they
            # take about as long each (0.4 to 0.8 s), so they overlap.
            figure = pool.submit(write_figure, runs, out_dir / "comparison.png", scenario)
            if record:
                partial = out_dir / f".{RECORDING}.merging"
                merge_recordings(
                    [p for p in parts if p],
                    str(partial),
                    "qp_servo",
                    joint_names=(scene or SceneSpec()).load(scenario).joints,
                )
                os.replace(partial, out_dir / RECORDING)  # Whole, or not there at all.
            figure.result()
            payload |= {"status": COMPLETE, "outputs": wanted}
            write_json(out_dir / "metrics.json", payload)
    finally:
        # After the pool has ended its workers: none writes a part any more, also
        # when a run failed or the comparison was interrupted (Ctrl-C, SIGTERM).
        for part in parts:
            if part:
                Path(part).unlink(missing_ok=True)
        (out_dir / f".{RECORDING}.merging").unlink(missing_ok=True)
    return runs


#: What :func:`compare` writes into its folder: removed first, so that a folder never
#: mixes the outputs of two comparisons (e.g. an old ``comparison.rrd`` beside new
#: metrics after ``--no-rrd``).
OUTPUTS = ("metrics.json", "comparison.png", "comparison.rrd")
RECORDING = "comparison.rrd"
#: ``metrics.json``'s ``status``: written as soon as the runs are done, then rewritten
#: once the figure and the recording are whole (its ``outputs`` lists what was
#: written). An interrupted comparison leaves the first.
INCOMPLETE = "incomplete: interrupted before the figure and the recording were written"
COMPLETE = "complete"


def write_figure(runs: Sequence[RunResult], path: Path, scenario: Scenario) -> Path:
    """:func:`~qp_servo.outputs.figure.plot_comparison` in a worker: the PNG's path (not
    the figure, which need not travel back)."""
    plot_comparison(runs, path, scenario)
    return path
