"""Wall time of the 5-controller reference comparison, serial and in parallel, and the
parallel efficiency.

Runs :func:`qp_servo.runs.compare.compare` (what ``qp-servo compare`` calls, recording on,
into a temporary folder) with ``jobs=1`` and with ``jobs`` = the core count, and reports both
wall times (worker start-up, the figure and the merge of recordings included: what a
user waits for) and ``parallel_efficiency = T_serial / (T_parallel x cores used)``.
The two alternate ``--repeats`` times (3) and the medians are reported, with every
time: on a shared machine one pair can differ from the next by a second.

Usage::

    python benchmarks/compare_rate.py [--duration 20] [--json out.json] [--no-rrd]
                                      [--jobs N] [--workers W] [--repeats 3]

``--jobs N`` gives the parallel comparison N cores (default: all); it runs in
:func:`qp_servo.runs.pool.balanced_workers` worker processes (5 runs on 2 cores: 3), or
``--workers W`` of them.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from qp_servo.runs.compare import DEFAULT_CONTROLLERS, compare
from qp_servo.runs.episode import ControllerSpec
from qp_servo.runs.pool import worker_count
from qp_servo.scenario import load_scenario


def timed(jobs: int, duration: float | None, record: bool, workers: int | None = None) -> float:
    scenario = load_scenario("circle").with_overrides(duration_s=duration)
    specs = [ControllerSpec(name) for name in DEFAULT_CONTROLLERS]
    with tempfile.TemporaryDirectory(prefix="compare_rate_") as tmp:
        t0 = time.perf_counter()
        compare(
            specs,
            scenario,
            Path(tmp),
            record=record,
            jobs=jobs,
            show_progress=False,
            workers=workers,
        )
        return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=None, help="simulated s (20)")
    parser.add_argument("--no-rrd", action="store_true", help="without the recording")
    parser.add_argument("--json", help="write the results here")
    parser.add_argument("--jobs", type=int, default=None, help="cores of the parallel run")
    parser.add_argument("--repeats", type=int, default=3, help="serial/parallel pairs (3)")
    parser.add_argument(
        "--workers", type=int, default=None, help="parallel worker processes (default: balanced)"
    )
    args = parser.parse_args(argv)
    available = os.cpu_count() or 1
    jobs = available if args.jobs is None else args.jobs
    if jobs < 1:
        parser.error("--jobs must be >= 1")
    if args.repeats < 1:
        parser.error("--repeats must be >= 1")
    if args.workers is not None and args.workers < 1:
        parser.error("--workers must be >= 1")
    n = len(DEFAULT_CONTROLLERS)
    cores = min(jobs, available, n)
    serial, parallel = [], []
    for i in range(args.repeats):
        serial.append(timed(1, args.duration, not args.no_rrd))
        parallel.append(timed(jobs, args.duration, not args.no_rrd, args.workers))
        print(
            f"pair {i + 1}/{args.repeats}: serial {serial[-1]:.1f} s, parallel "
            f"{parallel[-1]:.1f} s",
            file=sys.stderr,
        )
    t_serial, t_parallel = statistics.median(serial), statistics.median(parallel)
    result = {
        "controllers": list(DEFAULT_CONTROLLERS),
        "cores": cores,
        "jobs": jobs,
        "workers": worker_count(n, jobs, args.workers),
        "repeats": args.repeats,
        "serial_wall_s": t_serial,
        "parallel_wall_s": t_parallel,
        "serial_walls_s": serial,
        "parallel_walls_s": parallel,
        "parallel_efficiency": t_serial / (t_parallel * cores),
        "recording": not args.no_rrd,
    }
    print(
        f"{n} controllers, recording {'on' if result['recording'] else 'off'}, median of "
        f"{args.repeats}: serial {t_serial:.1f} s, {cores} cores ({result['workers']} "
        f"workers) {t_parallel:.1f} s; parallel efficiency "
        f"{result['parallel_efficiency']:.2f}"
    )
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
