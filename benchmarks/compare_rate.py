"""Wall time of the 5-controller reference comparison, serial and in parallel, and the
parallel efficiency (issue 14).

Runs ``qp_servo.compare`` (the function ``qp-servo compare`` calls, recording on, into a
temporary folder) with ``jobs=1`` and with ``jobs`` = the core count, and reports both
wall times (worker start-up and the merge of recordings included: what a user waits
for) and ``parallel_efficiency = T_serial / (T_parallel x cores used)``.

Usage::

    python benchmarks/compare_rate.py [--duration 20] [--json out.json] [--no-rrd] [--jobs N]

``--jobs N`` runs the parallel comparison in N worker processes (default: the core
count); the cores used stay min(cores, controllers), so N above the core count
measures what oversubscribing the cores gives.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from qp_servo.compare import DEFAULT_CONTROLLERS, ControllerSpec, compare
from qp_servo.scenario import load_scenario


def timed(jobs: int, duration: float | None, record: bool) -> float:
    scenario = load_scenario("circle").with_overrides(duration_s=duration)
    specs = [ControllerSpec(name) for name in DEFAULT_CONTROLLERS]
    with tempfile.TemporaryDirectory(prefix="compare_rate_") as tmp:
        t0 = time.perf_counter()
        compare(specs, scenario, Path(tmp), record=record, jobs=jobs, show_progress=False)
        return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=None, help="simulated s (20)")
    parser.add_argument("--no-rrd", action="store_true", help="without the recording")
    parser.add_argument("--json", help="write the results here")
    parser.add_argument("--jobs", type=int, default=None, help="worker processes (cores)")
    args = parser.parse_args(argv)
    cores = min(os.cpu_count() or 1, len(DEFAULT_CONTROLLERS))
    jobs = cores if args.jobs is None else args.jobs
    if jobs < 1:
        parser.error("--jobs must be >= 1")
    serial = timed(1, args.duration, not args.no_rrd)
    parallel = timed(jobs, args.duration, not args.no_rrd)
    result = {
        "controllers": list(DEFAULT_CONTROLLERS),
        "cores": cores,
        "jobs": jobs,
        "serial_wall_s": serial,
        "parallel_wall_s": parallel,
        "parallel_efficiency": serial / (parallel * cores),
        "recording": not args.no_rrd,
    }
    print(
        f"{len(DEFAULT_CONTROLLERS)} controllers, recording "
        f"{'on' if result['recording'] else 'off'}: serial "
        f"{serial:.1f} s, {jobs} jobs on {cores} cores {parallel:.1f} s; parallel efficiency "
        f"{result['parallel_efficiency']:.2f}"
    )
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
