"""``qp-servo live``: a law drives a robot from a camera in wall-clock time.

``--driver franky:HOST`` is a Franka FR3 or Panda (or franky-sim) through franky (the
``franka`` extra); ``--driver sim`` is the scene's own arm simulated in real time.
``--source rendered`` draws the scene at the measured joints (the target on the
scenario's trajectory); a device index, file or URL is read with OpenCV, its
detections undistorted through ``--intrinsics`` (the law's camera, as for ``run``) and
its mount on the arm read from ``--camera-mount``. The scene's flags are ``run``'s:
``--scene``, ``--camera`` (its eye camera), ``--target-body``. Exit codes: 0 done, 1 a
robot or camera fault (one line), 2 bad input or a refused start, 130 / 143 stopped by
SIGINT / SIGTERM (the arm stopped, the recording closed). docs/real-robot.md is the
bring-up guide.
"""

from __future__ import annotations

import argparse
import math
import sys
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..calibration.files import MountRecord
from ..exceptions import LiveError, LoopFault
from ..json_files import write_json
from ..lens import Lens
from ..live.clock import RobotClock, WallClock
from ..live.loop import LiveLoop
from ..live.opencv_camera import OpenCVCamera, parse_source
from ..live.period_metrics import LIVE_METRIC_KEYS, period_counts
from ..live.rendered_eye import RenderedEye
from ..live.result import LiveResult
from ..live.settings import MAX_HOLD_PERIODS, MAX_LOST_TIMEOUT_S, LiveSettings
from ..live.simulated_driver import SimulatedDriver
from ..live.start_configuration import (
    START_TOLERANCE_RAD,
    check_start_configuration,
    move_to_start,
    start_distance,
)
from ..live.stop import StopRequest, exit_code, stop_on_signals
from ..loop.placement import camera_pose_at, check_in_view, place_target
from ..loop.start import check_scenario_scene, start_configuration
from ..metrics import METRIC_KEYS
from ..outputs.progress import Progress
from ..outputs.table import print_table
from ..recording import Recorder, close_stream
from ..runs.episode import ControllerSpec
from ..scenario import MAX_DURATION_S, RATE_RANGE_HZ, Scenario, load_scenario
from ..scene.contract import Scene, load_scene
from ..targets.base import DESIRED_DEPTH_M
from .args import (
    UsageError,
    add_calibration_flags,
    add_controller_flags,
    add_format,
    add_recording_flags,
    calibration_from_args,
    integer,
    joint_values,
    number,
    open_sink,
    typed_controller_specs,
    writable_file,
)

#: Exit code of a run ended by a robot or camera fault.
EXIT_FAULT = 1
#: The default scenario of a live run: a static target on the optical axis.
DEFAULT_SCENARIO = "static"
#: ``--source`` of the rendered eye.
RENDERED = "rendered"


@dataclass(frozen=True)
class DriverSpec:
    """``--driver``: ``sim``, or ``franky`` and its host."""

    kind: str
    host: str | None = None

    def __str__(self) -> str:
        return self.kind if self.host is None else f"{self.kind}:{self.host}"


def driver_spec(text: str) -> DriverSpec:
    """Parse ``--driver franky:HOST|sim``."""
    if text == "sim":
        return DriverSpec("sim")
    kind, sep, host = text.partition(":")
    if kind == "franky" and sep and host.strip():
        return DriverSpec("franky", host.strip())
    raise argparse.ArgumentTypeError(f"--driver must be franky:HOST or sim, got {text!r}")


def duration(text: str) -> float:
    """``--duration S`` (s > 0), or ``forever`` (infinite): until stopped."""
    if text.strip().lower() == "forever":
        return math.inf
    return number("--duration", 0.0)(text)


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``live`` to ``qp-servo``'s subparsers."""
    p = subparsers.add_parser(
        "live",
        help="drive a robot (a Franka through franky, or the simulated arm) from a camera",
        description="Run a controller in wall-clock time on a robot: a Franka FR3 or Panda "
        "through franky (franky:HOST; franky-sim too) or the scene's arm simulated in real "
        "time (sim), from a rendered eye or an OpenCV camera. docs/real-robot.md is the "
        "bring-up guide.",
    )
    _add_driver_flags(p)
    _add_source_flags(p)
    p.add_argument("--scene", required=True, help="built-in scene name or MJCF path")
    p.add_argument("--camera", default="eye", help="the scene's eye camera")
    p.add_argument("--target-body", default="target", help="the scene's target body")
    p.add_argument("--controller", required=True, help="preset name, see `qp-servo list`")
    add_controller_flags(p)
    add_calibration_flags(p)
    _add_run_flags(p.add_argument_group("run"))
    add_recording_flags(p)
    p.add_argument("--metrics-json", help="write the run's metrics to this JSON file")
    add_format(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _add_driver_flags(p: argparse.ArgumentParser) -> None:
    """``--driver``, ``--clock``, ``--realtime``: the robot and its clock."""
    p.add_argument(
        "--driver",
        required=True,
        type=driver_spec,
        help="the robot: franky:HOST (a Franka, or franky-sim) or sim (the scene's arm "
        "simulated in real time)",
    )
    p.add_argument(
        "--clock",
        choices=("wall", "robot"),
        default="wall",
        help="the loop's clock: the machine's (a real arm), or the robot's own (franky-sim "
        "slower than real time slows the whole run with it, the rendered target included)",
    )
    p.add_argument(
        "--realtime",
        action="store_true",
        help="franky: enforce libfranka's real-time scheduling (a real arm on a PREEMPT_RT "
        "kernel); by default it is not required (any kernel, franky-sim)",
    )


def _add_source_flags(p: argparse.ArgumentParser) -> None:
    """``--source``, ``--source-fps``, ``--source-latency``: where the frames come from."""
    p.add_argument(
        "--source",
        default=RENDERED,
        help="where the frames come from: rendered (the scene drawn at the measured "
        "joints), or an OpenCV source: a device index, a video file or a URL",
    )
    p.add_argument(
        "--source-fps",
        type=number("--source-fps", 0.0),
        metavar="HZ",
        help="rendered: render on its own thread at this rate (default: a triggered "
        "camera, one fresh frame per period)",
    )
    p.add_argument(
        "--source-latency",
        type=number("--source-latency", 0.0, strict=False),
        default=0.0,
        metavar="S",
        help="an OpenCV source's latency (exposure to delivery), subtracted from its stamps",
    )


def _add_run_flags(g) -> None:
    """The scenario's flags, the start and the watchdog."""
    g.add_argument(
        "--scenario",
        default=DEFAULT_SCENARIO,
        help="scenario name or TOML path: the rendered target's trajectory, the rate, the "
        "duration and the start configuration q0",
    )
    g.add_argument("--trajectory", help="the rendered target's trajectory NAME[:key=value,...]")
    g.add_argument(
        "--duration",
        type=duration,
        help=f"wall-clock seconds (at most {MAX_DURATION_S:g}), or forever (default: scenario's)",
    )
    g.add_argument(
        "--rate",
        type=number("--rate", 0.0),
        help=f"control rate, Hz ({RATE_RANGE_HZ[0]:g} to {RATE_RANGE_HZ[1]:g})",
    )
    g.add_argument(
        "--q0", type=joint_values, help="the start configuration (default: the scene's home)"
    )
    g.add_argument(
        "--move-to-start",
        action="store_true",
        help="first move the arm to the start configuration, slowly (10 %% of each bound), "
        "along a straight line in joint space",
    )
    g.add_argument(
        "--start-tolerance",
        type=number("--start-tolerance", 0.0),
        default=START_TOLERANCE_RAD,
        metavar="RAD",
        help="the largest joint error from the start configuration accepted without moving",
    )
    for flag, kind, key, text in (
        ("--hold-periods", number("--hold-periods", 0.0), "hold_periods",
         f"each command's dead-man hold, in periods (at most {MAX_HOLD_PERIODS:g})"),
        ("--stale-periods", integer("--stale-periods", 1), "stale_periods",
         "rest the arm after N periods without a new frame"),
        ("--lost-timeout", number("--lost-timeout", 0.0), "lost_timeout_s",
         "rest the arm when the target has been lost this long "
         f"(at most {MAX_LOST_TIMEOUT_S:g} s)"),
    ):  # fmt: skip
        metavar = "S" if key == "lost_timeout_s" else "N"
        g.add_argument(
            flag, type=kind, default=getattr(LiveSettings, key), metavar=metavar, help=text
        )
    g.add_argument(
        "--dry-run", action="store_true", help="run everything but command zero velocity"
    )


# ---------------------------------------------------------------------- set-up


@dataclass(frozen=True)
class _Run:
    """What ``live`` runs, from its flags, checked before anything moves."""

    scenario: Scenario
    scene: Scene
    controller: ControllerSpec
    settings: LiveSettings
    lens: Lens | None
    mount: MountRecord | None
    q_start: np.ndarray
    metrics_path: Path | None


def _run_of(args: argparse.Namespace) -> _Run:
    """The run the flags ask for (exit 2 on bad input, before anything moves)."""
    scenario = _scenario(args)
    scene = _scene(args, scenario)
    (spec,) = typed_controller_specs([args.controller], args)
    if args.dry_run and args.move_to_start:
        raise UsageError("--move-to-start moves the arm: not in a --dry-run")
    if args.clock == "robot" and args.driver.kind != "franky":
        raise UsageError(
            "--clock robot is for --driver franky (the simulated arm runs on the wall)"
        )
    if args.clock == "robot" and args.source != RENDERED:
        raise UsageError("--clock robot is for --source rendered (a real camera runs on the wall)")
    lens, mount = _calibration(args)
    settings = LiveSettings(
        rate_hz=scenario.rate_hz,
        duration_s=None if args.duration == math.inf else scenario.duration_s,
        hold_periods=args.hold_periods,
        stale_periods=args.stale_periods,
        lost_timeout_s=args.lost_timeout,
        dry_run=args.dry_run,
    )
    q_start = start_configuration(scene, scenario, scene.kinematics().limits)
    metrics_path = writable_file(args.metrics_json, "--metrics-json") if args.metrics_json else None
    return _Run(scenario, scene, spec, settings, lens, mount, q_start, metrics_path)


def _scenario(args: argparse.Namespace) -> Scenario:
    scenario = load_scenario(args.scenario)
    finite = args.duration is not None and math.isfinite(args.duration)
    return scenario.with_overrides(
        trajectory=args.trajectory,
        rate_hz=args.rate,
        q0=args.q0,
        duration_s=args.duration if finite else None,
    )


def _scene(args: argparse.Namespace, scenario: Scenario) -> Scene:
    scene = load_scene(args.scene, camera=args.camera, target_body=args.target_body)
    check_scenario_scene(scenario, scene)
    if scene.actuators is None and args.driver.kind == "sim":
        raise UsageError(f"--driver sim needs velocity servos: {scene.missing_actuator}")
    return scene


def _calibration(args: argparse.Namespace) -> tuple[Lens | None, MountRecord | None]:
    """The camera's calibration and mount (:func:`calibration_from_args`), checked
    early: an OpenCV source needs its calibration."""
    if args.source != RENDERED:
        if args.source_fps is not None:
            raise UsageError("--source-fps is for --source rendered")
        parse_source(args.source)
        if args.intrinsics is None:
            raise UsageError(
                f"source {args.source!r} needs its calibration: --intrinsics FILE (an "
                "intrinsics file, qp_servo.calibration.save_intrinsics; docs/real-robot.md)"
            )
    return calibration_from_args(args)


def _driver(spec: DriverSpec, scene: Scene, q_start, settings: LiveSettings, clock, realtime):
    """The robot driver (franky imported only when asked for: an optional extra)."""
    hold = settings.hold_periods * settings.period
    if spec.kind == "sim":
        return SimulatedDriver(scene, q0=q_start, clock=clock, max_hold_s=max(0.2, hold))
    from ..live.franky_driver import FrankyDriver  # Optional extra: says how to install it.

    return FrankyDriver(
        spec.host,
        scene.kinematics().limits,
        max_hold_s=max(0.2, hold),
        joint_names=scene.joints,
        realtime=realtime,
    )


def _source(args, run: _Run, driver, clock):
    """The camera source, and the target's orientation (records) if it is known."""
    scene, scenario = run.scene, run.scenario
    if args.source != RENDERED:
        source = parse_source(args.source)
        return OpenCVCamera(source, run.lens, clock, latency_s=args.source_latency), None
    rot, pos, home = camera_pose_at(scene, run.q_start)
    placement = place_target(scenario, rot, pos, home, DESIRED_DEPTH_M)
    eye = RenderedEye(
        scene,
        placement,
        driver.read,
        clock,
        fps=args.source_fps,
        width=scenario.width,
        height=scenario.height,
        fovy_deg=scenario.fovy_deg,
    )
    try:
        where = f"scene {scene.name}, scenario {scenario.name}"
        check_in_view(placement, scene.target, rot, pos, eye.intrinsics, where)
    except BaseException:
        eye.close()
        raise
    return eye, placement.rotation


def _to_start(args, run: _Run, driver, clock, request: StopRequest) -> int | None:
    """Move the arm to the start configuration if asked (None, or the exit code of a
    stop during the move), then refuse an arm too far from it."""
    distance, _ = start_distance(driver.read().q, run.q_start)
    if args.move_to_start and distance > args.start_tolerance:
        print(
            f"moving to the start configuration ({distance:.3f} rad away), slowly",
            file=sys.stderr,
        )
        try:
            move_to_start(driver, run.q_start, clock, run.settings.period, stop=request)
        except LiveError:
            if not request.is_set():
                raise
            print(f"qp-servo: stopped ({request.reason}) before the run", file=sys.stderr)
            return exit_code(request)
    q = driver.read().q
    check_start_configuration(q, run.q_start, tuple(run.scene.joints), args.start_tolerance)
    return None


# ---------------------------------------------------------------------- output


def _metrics(result: LiveResult, loop: LiveLoop, spec, args, scenario: Scenario) -> dict:
    meta = {
        "controller": spec.name,
        "descriptor": loop.law.descriptor.name,
        "law": loop.law.name,
        "trajectory": scenario.trajectory if args.source == RENDERED else None,
        "seed": scenario.seed,
        "duration_s": loop.settings.duration_s,
        "rate_hz": loop.settings.rate_hz,
        "scenario": scenario.name,
        "scene": loop.scene.name,
        "robot": loop.scene.robot,
        "target": loop.scene.target.kind,
        "driver": str(args.driver),
        "camera": args.source,
    } | loop.law.metadata()
    metrics = meta | result.metrics
    keys = (*METRIC_KEYS, *LIVE_METRIC_KEYS)
    return {k: metrics.get(k) for k in keys} | {k: v for k, v in metrics.items() if k not in keys}


def _summary_line(metrics: dict, planned: int | None) -> str:
    def ms(key: str) -> str:
        value = metrics.get(key)
        return "-" if value is None else f"{value:.1f} ms"

    rtf = metrics.get("realtime_factor")
    stop = metrics.get("stop_robot_s")
    return (
        f"live: {period_counts(metrics, metrics['rate_hz'], planned)}; "
        f"latency p50 {ms('latency_ms_p50')}, "
        f"p99 {ms('latency_ms_p99')}; robot time {metrics.get('robot_time_s') or 0.0:.2f} s"
        + ("" if rtf is None else f" ({rtf:.2f} x real time)")
        + f"; stopped: {metrics.get('stop_reason')}"
        + ("" if stop is None else f" (at rest {1e3 * stop:.0f} ms after the stop)")
        + (" [dry run: nothing was commanded]" if metrics.get("dry_run") else "")
    )


def _report(result: LiveResult, loop: LiveLoop, run: _Run, args, fault: str | None) -> None:
    """Print the metrics table (stdout, alone: it parses), the summary line and the
    events (stderr); write the metrics file."""
    metrics = _metrics(result, loop, run.controller, args, run.scenario)
    if fault is not None:
        metrics["fault"] = fault
    print_table([metrics], args.format)
    print(_summary_line(metrics, loop.settings.n_steps), file=sys.stderr)
    for line in result.events:
        print(f"  {line}", file=sys.stderr)
    if args.rrd:
        print(f"recording written to {args.rrd} (open it with: rerun {args.rrd})", file=sys.stderr)
    if run.metrics_path is not None:
        write_json(run.metrics_path, metrics)
        print(f"metrics written to {run.metrics_path}", file=sys.stderr)


# ---------------------------------------------------------------------- main


def main(args: argparse.Namespace) -> int:
    """Run the command; its exit code."""
    run = _run_of(args)
    settings = run.settings
    clock = WallClock()
    code = 0
    fault: str | None = None
    with ExitStack() as stack:
        stream = open_sink(args)
        stack.callback(close_stream, stream)
        driver = _driver(args.driver, run.scene, run.q_start, settings, clock, args.realtime)
        stack.callback(driver.close)
        if args.clock == "robot":
            clock = RobotClock(driver.read)
        camera, rotation = _source(args, run, driver, clock)
        stack.callback(camera.close)
        loop = LiveLoop(
            driver, camera, run.controller.factory(), run.scene, settings,
            calibration=run.lens, camera_mount=run.mount, clock=clock, target_rotation=rotation,
        )  # fmt: skip
        request = stack.enter_context(StopRequest())
        stack.enter_context(stop_on_signals(request))
        stopped = _to_start(args, run, driver, clock, request)
        if stopped is not None:
            return stopped
        observers = []
        if stream is not None:
            recorder = Recorder(
                stream, loop.info(run.controller.name), loop.model, loop.arm_bodies,
                image_every=args.image_every,
            )  # fmt: skip
            stack.callback(recorder.close)
            observers.append(recorder)
        n = settings.n_steps
        bar = Progress(n or 1, "periods", enabled=not args.quiet and n is not None)
        what = "a dry run (zero commanded)" if settings.dry_run else "servoing"
        print(
            f"live: {what} at {settings.rate_hz:g} Hz on {args.driver} (Ctrl-C stops the arm)",
            file=sys.stderr,
            flush=True,
        )
        try:
            result = loop.run(observers, keep_images=stream is not None, stop=request, progress=bar)
        except LoopFault as exc:
            result, fault = exc.result, str(exc)
            print(f"qp-servo: error: {fault}", file=sys.stderr, flush=True)
            code = EXIT_FAULT
        bar.close()
        signalled = exit_code(request)
        if signalled is not None and fault is None:
            code = signalled
    _report(result, loop, run, args, fault)
    return code
