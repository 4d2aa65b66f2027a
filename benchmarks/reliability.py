"""The reliability tables of docs/reliability.md, from per-step data.

- ``lost_and_found``: every preset's centre error 0.04 s after the sphere reappears
  (t = 2.02 s), 1 s later (2.98 s) and at the end, with its lost steps;
- ``wrist_singularity``: how often q5 crosses 0 (or its smallest |q5|), the largest
  commanded joint speed, velocity-bound and joint-limit steps, mean centre error.

Each run is one :func:`qp_servo.run_controller` with an observer keeping the step
records; runs go to ``--jobs`` spawned processes (default: the CPU count). Markdown
tables go to stdout.

Usage::

    python benchmarks/reliability.py                 # both scenarios, every preset
    python benchmarks/reliability.py --json out.json --jobs 4
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from qp_servo.runs.compare import DEFAULT_CONTROLLERS
from qp_servo.runs.episode import ControllerSpec, run_controller
from qp_servo.runs.pool import EpisodePool, worker_count
from qp_servo.scenario import load_scenario

PRESETS = (*DEFAULT_CONTROLLERS, "qp-image")
WRIST_PRESETS = ("pinv", *PRESETS)


def episode(args: tuple[str, str]) -> tuple[str, str, dict]:
    """One preset on one scenario: the per-step series the tables need."""
    name, scenario = args
    records: list = []
    result = run_controller(
        ControllerSpec(name), load_scenario(scenario), lambda loop: [records.append]
    )
    return (
        name,
        scenario,
        {
            "metrics": result.metrics,
            "time": [r.time_s for r in records],
            "center": [r.center_error_px for r in records],
            "q5": [float(r.q[4]) for r in records],
            "speed": [float(np.abs(r.qdot_cmd).max()) for r in records],
        },
    )


def lost_table(runs: dict) -> str:
    lines = [
        "| controller | lost steps | at 2.02 s | at 2.98 s | at the end |",
        "|---|---:|---:|---:|---:|",
    ]
    for name in PRESETS:
        run = runs[name]
        t, c = np.array(run["time"]), np.array(run["center"])
        at = [c[int(np.argmin(np.abs(t - x)))] for x in (2.02, 2.98)]
        lines.append(
            f"| {name} | {run['metrics']['target_lost_steps']} | {at[0]:.2f} | {at[1]:.2f} "
            f"| {c[-1]:.2f} |"
        )
    return "\n".join(lines)


def wrist_table(runs: dict) -> str:
    lines = [
        "| controller | q5 crosses 0 | max \\|q̇_cmd\\| rad/s | velocity-bound steps | "
        "joint-limit steps | mean centre error px |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for name in WRIST_PRESETS:
        run = runs[name]
        q5 = np.array(run["q5"])
        crossings = int(np.count_nonzero(np.diff(np.sign(q5))))
        crossed = f"{crossings} times" if crossings else f"no (min {np.abs(q5).min():.3f})"
        m = run["metrics"]
        lines.append(
            f"| {name} | {crossed} | {max(run['speed']):.2f} | "
            f"{m['velocity_limit_violations']} | {m['joint_limit_violations']} | "
            f"{m['center_error_px']:.1f} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", help="also write the per-run metrics here")
    parser.add_argument("--jobs", type=int, help="worker processes (default: the CPU count)")
    args = parser.parse_args(argv)
    jobs = [(n, "lost_and_found") for n in PRESETS] + [
        (n, "wrist_singularity") for n in WRIST_PRESETS
    ]
    cores = os.cpu_count() or 1
    workers = worker_count(len(jobs), cores, args.jobs or cores)
    found: dict[int, tuple[str, str, dict]] = {}
    with EpisodePool(workers) as pool:
        for index, (name, scenario, run) in pool.imap_unordered(episode, [(j,) for j in jobs]):
            found[index] = name, scenario, run
            print(f"{scenario}: {name} done", file=sys.stderr)
    runs: dict[str, dict] = {"lost_and_found": {}, "wrist_singularity": {}}
    for name, scenario, run in (found[i] for i in range(len(jobs))):  # In the jobs' order.
        runs[scenario][name] = run
    print("lost_and_found:\n\n" + lost_table(runs["lost_and_found"]) + "\n")
    print("wrist_singularity:\n\n" + wrist_table(runs["wrist_singularity"]))
    if args.json:
        metrics = {s: {n: r["metrics"] for n, r in v.items()} for s, v in runs.items()}
        with open(args.json, "w") as fh:
            json.dump(metrics, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
