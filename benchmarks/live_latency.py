"""Late periods and frame-to-command latency of the wall-clock loop, per control rate.

One run per rate (default 30 and 50 Hz) of ``qp-servo live``'s loop
(:class:`qp_servo.live.loop.LiveLoop`, wall clock) with the rendered eye, on

- ``--driver sim``: the scene's arm simulated in wall-clock time (default: the Puma's
  ``sphere_tracking``), no Franka software; or
- ``--driver franky-sim``: franky-sim started here as a separate process (``franky-sim
  -s mujoco``, stopped by PID at the end), driven through franky (default scene
  ``fr3_sphere``); ``--clock robot`` runs the loop on franky-sim's clock
  (:class:`~qp_servo.live.clock.RobotClock`; periods and latencies then in robot time).
  A run a fault ends (franky-sim stalling on a loaded machine reads as a dead link)
  reports its periods so far and the fault.

Reported per rate: periods run, late periods (sent after the period's end, plus
skipped deadlines), skipped deadlines, the frame-to-command latency (capture to send,
p50 / p99 / max, ms), the law's step time, the robot's real-time factor, the steady
centre error (a sanity check that the loop servoed), and the median time of each of
the loop's stages (its ``timing`` hook: poll, camera (the triggered eye renders),
detect, state, law, send, observe). The machine's load
average is recorded before and after: on shared cores the figures depend on it.

Usage::

    python benchmarks/live_latency.py                     # sim, 30 and 50 Hz, 10 s each
    python benchmarks/live_latency.py --driver franky-sim --json live.json
    python benchmarks/live_latency.py --source-fps 30     # a free-running rendered camera
    python benchmarks/live_latency.py --quick             # 1 s at 50 Hz (seconds)
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
from machine import code_state, machine_info, package_versions, write_json

from qp_servo.exceptions import LoopFault
from qp_servo.laws.presets import make_factory
from qp_servo.live.clock import RobotClock, WallClock
from qp_servo.live.loop import STAGES, LiveLoop
from qp_servo.live.rendered_eye import RenderedEye
from qp_servo.live.settings import LiveSettings
from qp_servo.live.simulated_driver import SimulatedDriver
from qp_servo.loop.placement import camera_pose_at, place_target
from qp_servo.scenario import load_scenario
from qp_servo.scene import load_scene
from qp_servo.targets.base import DESIRED_DEPTH_M

PACKAGES = ("numpy", "mujoco", "opencv-python-headless", "franky-control", "franky-sim")
KEYS = (
    "steps",
    "late_periods",
    "skipped_periods",
    "latency_ms_p50",
    "latency_ms_p99",
    "latency_ms_max",
    "step_time_us_median",
    "step_time_us_p99",
    "realtime_factor",
    "center_error_px_steady",
    "velocity_limit_violations",
)
_HOST_LINE = re.compile(r"Connect to the server using '([^']+)'")


class FrankySim:
    """franky-sim in its own process (its 1 kHz loop must not share our GIL)."""

    def __init__(self, timeout_s: float = 30.0) -> None:
        sibling = Path(sys.executable).with_name("franky-sim")
        exe = str(sibling) if sibling.is_file() else shutil.which("franky-sim")
        if exe is None:
            raise SystemExit("franky-sim is not installed (pip install franky-sim)")
        self.process = subprocess.Popen(
            [exe, "-s", "mujoco"],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env=dict(os.environ, PYTHONUNBUFFERED="1"),
        )
        found = threading.Event()
        self.host = None

        def drain() -> None:  # Keeps the pipe from filling.
            for line in self.process.stdout:
                match = _HOST_LINE.search(line)
                if match and self.host is None:
                    self.host = match.group(1)
                    found.set()

        threading.Thread(target=drain, daemon=True).start()
        if not found.wait(timeout_s):
            self.stop()
            raise SystemExit(f"franky-sim printed no host within {timeout_s} s")

    def stop(self) -> None:
        if self.process.poll() is None:
            os.kill(self.process.pid, signal.SIGINT)
            try:
                self.process.wait(2.0)
            except subprocess.TimeoutExpired:
                os.kill(self.process.pid, signal.SIGKILL)
                self.process.wait()


def run_rate(args, scene, rate: float, host: str | None) -> dict:
    """One live run at ``rate`` Hz; its timing metrics."""
    scenario = load_scenario(args.scenario).with_overrides(rate_hz=rate)
    clock = WallClock()
    if host is None:
        driver = SimulatedDriver(scene, clock=clock)
    else:
        from qp_servo.live.franky_driver import FrankyDriver  # The optional extra.

        driver = FrankyDriver(host, scene.kinematics().limits)
        if args.clock == "robot":
            clock = RobotClock(driver.read)
    try:
        rot, pos, home = camera_pose_at(scene, scene.home)
        placement = place_target(scenario, rot, pos, home, DESIRED_DEPTH_M)
        eye = RenderedEye(scene, placement, driver.read, clock, fps=args.source_fps)
        try:
            settings = LiveSettings(rate_hz=rate, duration_s=args.duration)
            stages: dict[str, list[float]] = {stage: [] for stage in STAGES}
            loop = LiveLoop(
                driver, eye, make_factory(args.controller), scene, settings, clock=clock,
                target_rotation=placement.rotation,
                timing=lambda stage, seconds: stages[stage].append(seconds),
            )  # fmt: skip
            try:
                result, fault = loop.run(), None
            except LoopFault as exc:  # franky-sim stalling on a loaded machine, say.
                result, fault = exc.result, str(exc)
        finally:
            eye.close()
    finally:
        driver.close()
    out = {key: result.metrics.get(key) for key in KEYS} | {"fault": fault}
    out["stage_ms_median"] = {k: 1e3 * float(np.median(v)) for k, v in stages.items() if v}
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--driver", choices=("sim", "franky-sim"), default="sim")
    p.add_argument("--scene", help="default: sphere_tracking (sim), fr3_sphere (franky-sim)")
    p.add_argument("--scenario", default="circle", help="the rendered target's scenario")
    p.add_argument("--controller", default="qp")
    p.add_argument("--rates", default="30,50", help="control rates, Hz, comma-separated")
    p.add_argument("--duration", type=float, default=10.0, help="wall-clock s per rate")
    p.add_argument("--source-fps", type=float, help="a free-running rendered eye at this rate")
    p.add_argument(
        "--clock",
        choices=("wall", "robot"),
        default="wall",
        help="franky-sim: the loop on the wall clock or on the robot's (RobotClock)",
    )
    p.add_argument("--quick", action="store_true", help="1 s at 50 Hz: a smoke run")
    p.add_argument("--json", help="write the report here")
    args = p.parse_args(argv)
    rates = [float(r) for r in args.rates.split(",")]
    if args.quick:
        rates, args.duration = [50.0], min(args.duration, 1.0)
    scene_name = args.scene or ("fr3_sphere" if args.driver == "franky-sim" else "sphere_tracking")
    scene = load_scene(scene_name)
    load_before = list(os.getloadavg())
    sim = FrankySim() if args.driver == "franky-sim" else None
    runs = {}
    try:
        for rate in rates:
            runs[f"{rate:g}"] = run_rate(args, scene, rate, None if sim is None else sim.host)
    finally:
        if sim is not None:
            sim.stop()
    report = {
        "robot": args.driver,
        "scene": scene_name,
        "controller": args.controller,
        "camera": "rendered" if args.source_fps is None else f"rendered at {args.source_fps} fps",
        "duration_s": args.duration,
        "clock": args.clock,
        "runs": runs,
        "load_average_before": load_before,
        "load_average_after": list(os.getloadavg()),
        "machine": machine_info(versions=package_versions(PACKAGES), code=code_state()),
    }
    print(f"{args.driver} on {scene_name}, {report['camera']}, {args.duration:g} s per rate")
    print(" rate  periods  late  skipped  latency p50   p99    max   RTF   centre px")
    for rate, r in runs.items():
        if r["fault"] is not None:
            print(f"{rate:>5}  ended by a fault after {r['steps']} periods: {r['fault']}")
        if not r["steps"]:
            continue
        print(
            f"{rate:>5}  {r['steps']:7d}  {r['late_periods']:4d}  {r['skipped_periods']:7d}"
            f"  {r['latency_ms_p50']:8.1f} ms {r['latency_ms_p99']:5.1f} {r['latency_ms_max']:6.1f}"
            f"  {r['realtime_factor']:.2f}  {r['center_error_px_steady'] or float('nan'):8.2f}"
        )
    for rate, r in runs.items():
        parts = ", ".join(f"{k} {v:.2f}" for k, v in r["stage_ms_median"].items())
        print(f"{rate:>5} Hz, median ms per stage: {parts}")
    print(f"load average before {load_before}, after {report['load_average_after']}")
    if args.json:
        write_json(args.json, report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
