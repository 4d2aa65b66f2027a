"""Robustness of every preset to camera noise, measurement latency and dropped frames.

Each preset (``paper-a``, ``paper-b``, ``paper-c``, ``qp``, ``qp-triangle``) runs the
reference scenario ``circle`` (20 s, dynamic, rendered at 640x480, seed 0) under each
condition; a condition overrides one scenario field and leaves every other at its
default:

- ``clean``: no perturbation;
- ``noise-0.5``, ``noise-1``, ``noise-2``: ``--pixel-noise`` 0.5, 1, 2 px (the detected
  ellipse's centre and semi-axes get N(0, sigma^2) each frame);
- ``latency-1``, ``latency-2``: ``--latency-steps`` 1, 2 (the detection reaches the law
  one or two control steps, 20 or 40 ms, late);
- ``drop-5%``: ``--drop-frames 0.05`` (a frame is lost with probability 0.05; the law
  gets no new frame that step and holds its command: ``dropped_frames``, not lost).

Reported per (preset, condition), with the definitions of ``qp_servo/metrics.py``:
steady (second half) centre error in px and its maximum, steady depth error in cm,
jitter (RMS commanded joint acceleration, rad/s^2), joint-limit and velocity-limit
violation steps, lost steps and solver failures (and, in the JSON, dropped frames and
relaxed QP steps). The runs go to a pool of 2 processes
(``spawn``: each renders with its own OpenGL context). Markdown tables (rows: presets,
columns: conditions) go to stdout, progress lines to stderr.

Usage::

    python benchmarks/robustness.py                      # 5 presets x 7 conditions, 20 s
    python benchmarks/robustness.py --quick              # 5 s episodes, 4 conditions
    python benchmarks/robustness.py --json robustness.json --presets qp,paper-c
    python benchmarks/robustness.py --conditions clean,latency-2 --duration 8
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import multiprocessing
import os
import signal
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np
from machine import code_state, machine_info

from qp_servo.compare import ControllerSpec, run_controller
from qp_servo.scenario import Scenario, load_scenario

PRESETS = ("paper-a", "paper-b", "paper-c", "qp", "qp-triangle")

#: name -> (column label, scenario overrides). Every other field keeps its default.
CONDITIONS: dict[str, tuple[str, dict]] = {
    "clean": ("clean", {}),
    "noise-0.5": ("noise 0.5 px", {"pixel_noise_px": 0.5}),
    "noise-1": ("noise 1 px", {"pixel_noise_px": 1.0}),
    "noise-2": ("noise 2 px", {"pixel_noise_px": 2.0}),
    "latency-1": ("latency 1", {"latency_steps": 1}),
    "latency-2": ("latency 2", {"latency_steps": 2}),
    "drop-5%": ("drop 5 %", {"drop_frames": 0.05}),
}
QUICK_CONDITIONS = ("clean", "noise-1", "latency-2", "drop-5%")
QUICK_DURATION_S = 5.0
WORKERS = 2

#: Metric keys copied into the per-(preset, condition) results.
REPORTED = (
    "center_error_px_steady",
    "center_error_px_steady_max",
    "depth_error_m_steady",
    "jitter_rad_s2",
    "jitter_rad_s2_steady",
    "chatter_hz",
    "joint_limit_violations",
    "velocity_limit_violations",
    "target_lost_steps",
    "solver_failures",
    "dropped_frames",
    "relaxed_steps",
    "steps",
    "wall_time_s",
)


def run_one(preset: str, condition: str, scenario: Scenario) -> dict:
    """One episode (runs in a worker process): the metrics of ``run_controller``, the
    steady maximum of the centre error and the steady jitter.

    The run's jitter (``jitter_rad_s2``, the README's definition) includes the start:
    with latency the first steps have no detection (zero command), so the step to the
    first real command counts as one large acceleration. ``jitter_rad_s2_steady`` is
    the same RMS over the second half only.
    """
    commands: list[np.ndarray] = []

    def keep_command(record) -> None:
        commands.append(np.array(record.qdot_cmd, dtype=float))

    result = run_controller(ControllerSpec(preset), scenario, lambda loop: [keep_command])
    centre = np.asarray(result.series["center_error_px"], dtype=float)
    steady = centre[len(centre) // 2 :]
    steady = steady[np.isfinite(steady)]
    metrics = dict(result.metrics)
    metrics["center_error_px_steady_max"] = float(np.max(steady)) if steady.size else None
    qdot = np.array(commands)[len(commands) // 2 :]
    accel = np.diff(qdot, axis=0) * scenario.rate_hz
    metrics["jitter_rad_s2_steady"] = (
        float(np.sqrt(np.mean(np.sum(accel**2, axis=1)))) if len(accel) else 0.0
    )
    metrics["condition"] = condition
    return metrics


def _finite_or_none(value):
    """JSON-safe copy: NaN and inf become null, numpy scalars become Python numbers."""
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite_or_none(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _machine_info() -> dict:
    """CPU, Python, load average, the git commit and whether qp_servo/ is modified."""
    return machine_info(mujoco_gl=os.environ.get("MUJOCO_GL"), **code_state())


def _num(x, fmt: str, scale: float = 1.0) -> str:
    if x is None or not isinstance(x, int | float) or not math.isfinite(x):
        return "—"
    return format(x * scale, fmt)


def _table(title: str, presets, conditions, cell) -> list[str]:
    labels = [CONDITIONS[c][0] for c in conditions]
    lines = [f"**{title}**", "", "| preset | " + " | ".join(labels) + " |"]
    lines.append("|---|" + "---:|" * len(conditions))
    for p in presets:
        lines.append(f"| {p} | " + " | ".join(cell(p, c) for c in conditions) + " |")
    return lines + [""]


def markdown(report: dict) -> str:
    """The tables: centre error, depth error, jitter, violations."""
    res = report["results"]
    presets, conditions = report["presets"], [c["name"] for c in report["conditions"]]
    sc = report["scenario"]
    head = (
        f"Scenario `{sc['name']}` ({sc['trajectory']}), {sc['duration_s']:g} s at "
        f"{sc['rate_hz']:g} Hz, {'kinematic' if sc['kinematic'] else 'dynamic'}, "
        f"{sc['width']}x{sc['height']}, seed {sc['seed']}; {len(report['runs'])} runs on "
        f"{report['workers']} workers in {report['wall_time_s']:.0f} s."
    )
    lines = [head, ""]
    lines += _table(
        "Steady centre error, px (mean over the second half; max in brackets)",
        presets,
        conditions,
        lambda p, c: (
            f"{_num(res[p][c]['center_error_px_steady'], '.2f')} "
            f"({_num(res[p][c]['center_error_px_steady_max'], '.1f')})"
        ),
    )
    lines += _table(
        "Steady depth error, cm",
        presets,
        conditions,
        lambda p, c: _num(res[p][c]["depth_error_m_steady"], ".2f", 100.0),
    )
    lines += _table(
        "Jitter (RMS commanded joint acceleration over the run; second half in brackets), rad/s²",
        presets,
        conditions,
        lambda p, c: (
            f"{_num(res[p][c]['jitter_rad_s2'], '.3f')} "
            f"({_num(res[p][c]['jitter_rad_s2_steady'], '.3f')})"
        ),
    )
    lines += _table(
        "Violations: joint-limit steps / velocity-limit steps / lost steps / solver failures",
        presets,
        conditions,
        lambda p, c: (
            f"{res[p][c]['joint_limit_violations']} / {res[p][c]['velocity_limit_violations']}"
            f" / {res[p][c]['target_lost_steps']} / {res[p][c]['solver_failures']}"
        ),
    )
    return "\n".join(lines).rstrip() + "\n"


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def _stop(pool: ProcessPoolExecutor) -> None:
    """Cancel the queued runs and end the workers (they would otherwise finish them)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        with contextlib.suppress(Exception):
            process.terminate()


def _collect(futures: dict, jobs: list, results: dict, runs: list, start: float) -> None:
    """Gather the runs as they finish, with a progress line each on stderr."""
    for done, future in enumerate(as_completed(futures), start=1):
        preset, condition = futures[future]
        metrics = future.result()
        runs.append(metrics)
        results[preset][condition] = {k: metrics.get(k) for k in REPORTED}
        print(
            f"[{done:2d}/{len(jobs)}] {preset:11s} {condition:9s}: centre "
            f"{_num(metrics['center_error_px_steady'], '.2f')} px, jitter "
            f"{metrics['jitter_rad_s2']:.3f} rad/s², viol. "
            f"{metrics['joint_limit_violations']}/{metrics['velocity_limit_violations']}, "
            f"lost {metrics['target_lost_steps']}, fail {metrics['solver_failures']}, "
            f"{metrics['wall_time_s']:.1f} s ({time.perf_counter() - start:.0f} s elapsed)",
            file=sys.stderr,
            flush=True,
        )


def _names(text: str, valid, what: str, parser: argparse.ArgumentParser) -> list[str]:
    names = [x.strip() for x in text.split(",") if x.strip()]
    bad = [x for x in names if x not in valid]
    if bad or not names:
        parser.error(f"unknown {what} {bad[0] if bad else text!r} (valid: {', '.join(valid)})")
    return names


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog="Conditions: "
        + "; ".join(
            f"{k} ({', '.join(f'{a}={b:g}' for a, b in v[1].items()) or 'no override'})"
            for k, v in CONDITIONS.items()
        ),
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help=f"{QUICK_DURATION_S:g} s episodes and conditions {','.join(QUICK_CONDITIONS)}".replace(
            "%", "%%"
        ),
    )
    parser.add_argument("--duration", type=float, default=None, help="episode length in s")
    parser.add_argument(
        "--presets", default=",".join(PRESETS), help="comma-separated presets (default all 5)"
    )
    parser.add_argument(
        "--conditions", default=None, help="comma-separated condition names (default all)"
    )
    parser.add_argument("--json", metavar="PATH", help="write the results as JSON")
    args = parser.parse_args(argv)

    duration = (
        args.duration if args.duration is not None else (QUICK_DURATION_S if args.quick else None)
    )
    if duration is not None and not (math.isfinite(duration) and duration > 0.0):
        parser.error("--duration must be a positive number")
    presets = _names(args.presets, PRESETS, "preset", parser)
    if args.conditions is not None:
        conditions = _names(args.conditions, CONDITIONS, "condition", parser)
    else:
        conditions = list(QUICK_CONDITIONS if args.quick else CONDITIONS)
    if args.json:
        try:
            Path(args.json).parent.mkdir(parents=True, exist_ok=True)
            Path(args.json).touch()
        except OSError as exc:
            parser.error(f"cannot write --json {args.json}: {exc.strerror or exc}")

    base = load_scenario("circle").with_overrides(duration_s=duration, seed=0)
    jobs = [(p, c, base.with_overrides(**CONDITIONS[c][1])) for p in presets for c in conditions]
    results: dict[str, dict[str, dict]] = {p: {} for p in presets}
    runs: list[dict] = []
    machine = _machine_info()  # Before the runs: the code they run.
    start = time.perf_counter()
    print(
        f"robustness: {len(jobs)} runs ({len(presets)} presets x {len(conditions)} conditions), "
        f"{base.duration_s:g} s each, {WORKERS} workers",
        file=sys.stderr,
        flush=True,
    )
    ctx = multiprocessing.get_context("spawn")
    signal.signal(signal.SIGTERM, _interrupt)
    with ProcessPoolExecutor(max_workers=WORKERS, mp_context=ctx) as pool:
        futures = {pool.submit(run_one, p, c, sc): (p, c) for p, c, sc in jobs}
        try:
            _collect(futures, jobs, results, runs, start)
        except BaseException:
            _stop(pool)
            raise
    order = {(p, c): i for i, (p, c, _) in enumerate(jobs)}
    runs.sort(key=lambda m: order[(m["controller"], m["condition"])])
    report = {
        "benchmark": "robustness",
        "scenario": base.to_dict(),
        "presets": presets,
        "conditions": [
            {"name": c, "label": CONDITIONS[c][0], "overrides": CONDITIONS[c][1]}
            for c in conditions
        ],
        "results": results,
        "runs": runs,
        "workers": WORKERS,
        "wall_time_s": time.perf_counter() - start,
        "machine": machine,
    }
    report = _finite_or_none(report)
    print(markdown(report))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(report, fh, indent=2, allow_nan=False)
            fh.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
