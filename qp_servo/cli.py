"""The ``qp-servo`` command line: ``list``, ``demo``, ``run`` and ``compare``.

Every user error (unknown name, malformed spec or file, bad number, unwritable path)
ends with exit code 2 and one line ``qp-servo: error: ...``, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

from .exceptions import QpServoError

EXIT_USAGE = 2


class UsageError(QpServoError):
    """A command-line argument is invalid."""


class _HelpFormatter(argparse.HelpFormatter):
    """Help that shows each option's default, where it has a meaningful one."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if (
            "default" not in text
            and default not in (None, False, [], argparse.SUPPRESS)
            and action.option_strings
        ):
            text += f" (default: {default})"
        return text


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit 2) instead of usage + error, and help that
    shows defaults."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str):  # type: ignore[override]
        raise UsageError(message)


def _number(kind: str, minimum: float | None = None, strict: bool = True, maximum=None):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{kind} must be a number, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{kind} must be finite, got {text!r}")
        if minimum is not None and (value <= minimum if strict else value < minimum):
            op = ">" if strict else ">="
            raise argparse.ArgumentTypeError(f"{kind} must be {op} {minimum:g}, got {text}")
        if maximum is not None and value >= maximum:
            raise argparse.ArgumentTypeError(f"{kind} must be < {maximum:g}, got {text}")
        return value

    parse.__name__ = kind
    return parse


def _integer(kind: str, minimum: int = 0):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{kind} must be a whole number, got {text!r}"
            ) from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{kind} must be >= {minimum}, got {text}")
        return value

    parse.__name__ = kind
    return parse


def _q0(text: str) -> tuple[float, ...]:
    parts = [p for p in text.replace(" ", "").split(",") if p]
    if not parts:
        raise argparse.ArgumentTypeError("--q0 needs comma-separated joint positions")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--q0 values must be numbers, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError("--q0 values must be finite")
    return values


def _law_option(text: str) -> tuple[str, str]:
    """``KEY=VALUE``, the value kept as text: it is typed by the law's signature in
    :func:`_specs` (:mod:`qp_servo.law_options`)."""
    from .law_options import InvalidLawOption, split_option

    try:
        return split_option(text)
    except InvalidLawOption as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _writable_file(path: str) -> Path:
    """Check an output file can be written, before any long work starts."""
    p = Path(path)
    if p.is_dir():
        raise UsageError(f"output path is a directory: {p}")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError(f"output directory does not exist: {parent}")
    if not os.access(parent, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise UsageError(f"cannot write to {p}")
    return p


def _writable_dir(path: str) -> Path:
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UsageError(f"--out is not a directory: {p}")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot create output directory {p}: {exc.strerror}") from None
    if not os.access(p, os.W_OK):
        raise UsageError(f"cannot write to output directory {p}")
    return p


def _add_scenario_flags(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("scenario (flags override the scenario file's fields)")
    g.add_argument("--scenario", default="circle", help="scenario name or TOML path")
    g.add_argument("--trajectory", help="target trajectory NAME[:key=value,...]")
    g.add_argument("--duration", type=_number("--duration", 0.0), help="simulated seconds")
    g.add_argument("--rate", type=_number("--rate", 0.0), help="camera/control rate in Hz")
    g.add_argument("--seed", type=_integer("--seed"), help="random seed (noise, drops)")
    g.add_argument(
        "--q0", type=_q0, help="start joint positions a,b,c,... (default: keyframe home)"
    )
    g.add_argument(
        "--kinematic",
        action="store_true",
        default=None,
        help="integrate commanded velocities exactly instead of dynamics",
    )
    g.add_argument(
        "--pixel-noise",
        type=_number("--pixel-noise", 0.0, strict=False),
        metavar="PX",
        help="Gaussian noise (std, px) on the detections",
    )
    g.add_argument(
        "--latency-steps",
        type=_integer("--latency-steps"),
        metavar="K",
        help="detections reach the law K control steps late",
    )
    g.add_argument(
        "--drop-frames",
        type=_number("--drop-frames", 0.0, False, 1.0),
        metavar="P",
        help="probability that a frame is lost",
    )
    g.add_argument("--width", type=_integer("--width", 16), help="image width px")
    g.add_argument("--height", type=_integer("--height", 16), help="image height px")
    g.add_argument("--fovy", type=_number("--fovy", 0.0, maximum=180.0), help="deg")


def _add_scene_flags(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("scene (any MJCF file; see the README's scene contract)")
    g.add_argument(
        "--scene",
        help="built-in scene name or MJCF path (default: the scenario's, else "
        "sphere_tracking, or free_camera_sphere with --robot free-camera)",
    )
    g.add_argument(
        "--robot",
        choices=("arm", "free-camera"),
        default="arm",
        help="what the law moves: the scene's arm, or a free-flying camera",
    )
    g.add_argument("--joints", help="controlled joints a,b,c (default: every hinge/slide)")
    g.add_argument("--camera", default="eye", help="the eye camera's name")
    g.add_argument("--target-body", default="target", help="the target's mocap body")
    g.add_argument(
        "--velocity-limit",
        type=_number("--velocity-limit", 0.0),
        help="kinematic mode: bound (rad/s) of joints whose actuator has no ctrlrange; "
        "free camera: bound on each linear velocity, m/s (default 1)",
    )


def _scene_spec(args):
    from .compare import SceneSpec

    joints = None
    if args.joints is not None:
        joints = tuple(j.strip() for j in args.joints.split(",") if j.strip())
        if not joints:
            raise UsageError("--joints names no joint")
    return SceneSpec(
        args.scene, args.robot, joints, args.camera, args.target_body, args.velocity_limit
    )


def _add_controller_flags(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("controller overrides")
    from .target import all_descriptor_names

    g.add_argument(
        "--descriptor",
        help=f"{', '.join(all_descriptor_names())} (the target's kind decides which apply)",
    )
    g.add_argument(
        "--gain",
        type=_number("--gain", 0.0),
        help="the law's gain (lambda in 1/s; k_rr for resolved rates)",
    )
    g.add_argument("--solver", help="QP backend (qp presets): see `qp-servo list`")
    g.add_argument(
        "--no-feedforward", action="store_true", help="QP: switch the target feed-forward off"
    )
    g.add_argument(
        "--law-option",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        type=_law_option,
        help="a law option, repeatable (e.g. smoothness=100, visibility_margin_px=none); "
        "`qp-servo list` names them",
    )


def _add_image_every(p) -> None:
    """``--image-every N``, shared by ``run`` and ``compare``."""
    p.add_argument(
        "--image-every",
        type=_integer("--image-every", 1),
        default=1,
        metavar="N",
        help="log the camera image every N steps",
    )


def _add_format(p) -> None:
    """``--format``, shared by ``run`` and ``compare``."""
    from .table import FORMATS

    p.add_argument(
        "--format",
        choices=FORMATS,
        default="text",
        help="how the metrics table is printed: aligned text (100 columns), markdown, csv or json",
    )


def _add_recording_flags(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("recording (Rerun); without a sink nothing is recorded")
    g.add_argument("--rrd", help="save the recording to this .rrd file")
    g.add_argument("--spawn", action="store_true", help="start a Rerun viewer")
    g.add_argument("--connect", metavar="URL", help="stream to a running viewer")
    _add_image_every(g)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="qp-servo",
        description="Image-based visual servoing of a simulated Puma 560 with an "
        "eye-in-hand camera: the paper's laws and a QP controller.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    sub.add_parser(
        "list",
        help="scenes, scenarios, controllers, descriptors, trajectories, QP solvers",
        description="List what is available.",
    )

    demo = sub.add_parser(
        "demo",
        help="render the eye camera once, detect the sphere, print its features",
        description="Render, detect, print features.",
    )
    demo.add_argument("--descriptor", default=None, help="only this descriptor")
    demo.add_argument("--save", help="also save the image as PNG here")
    demo.add_argument("--scene", help="built-in scene name or MJCF path (sphere_tracking)")

    run = sub.add_parser(
        "run",
        help="run one controller on a scenario",
        description="Run one controller on a scenario and print its metrics.",
    )
    run.add_argument("--controller", required=True, help="preset name, see `qp-servo list`")
    _add_controller_flags(run)
    _add_scene_flags(run)
    _add_scenario_flags(run)
    _add_recording_flags(run)
    run.add_argument("--metrics-json", help="write the run's metrics to this JSON file")
    _add_format(run)
    run.add_argument("--quiet", action="store_true", help="no progress bar")

    cmp_ = sub.add_parser(
        "compare",
        help="run several controllers on the same scenario side by side",
        description="Run controllers on one scenario (in parallel processes), print a "
        "table, write DIR/metrics.json, DIR/comparison.png and DIR/comparison.rrd.",
    )
    cmp_.add_argument(
        "--controllers",
        help="comma-separated presets (default: paper-a,paper-b,paper-c,qp,qp-triangle)",
    )
    cmp_.add_argument("--out", required=True, help="output directory")
    cmp_.add_argument("--no-rrd", action="store_true", help="do not write comparison.rrd")
    _add_format(cmp_)
    cmp_.add_argument(
        "--jobs",
        type=_integer("--jobs", 1),
        help="cores to use (default: all); the runs go to as many worker processes as "
        "balance them (5 runs on 2 cores: 3)",
    )
    _add_image_every(cmp_)
    cmp_.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_controller_flags(cmp_)
    _add_scene_flags(cmp_)
    _add_scenario_flags(cmp_)

    from .sweep import command as sweep_command

    sweep_command.add_parser(sub)
    return parser


def _scenario(args):
    from .scenario import load_scenario

    scenario = load_scenario(args.scenario)
    return scenario.with_overrides(
        trajectory=args.trajectory,
        duration_s=args.duration,
        rate_hz=args.rate,
        seed=args.seed,
        q0=args.q0,
        kinematic=args.kinematic,
        pixel_noise_px=args.pixel_noise,
        latency_steps=args.latency_steps,
        drop_frames=args.drop_frames,
        width=args.width,
        height=args.height,
        fovy_deg=args.fovy,
    )


def _specs(names: list[str], args, scenario):
    from .compare import ControllerSpec
    from .controllers.presets import check_preset_name
    from .controllers.qp import available_solvers
    from .target import check_descriptor_name

    if args.descriptor is not None:
        check_descriptor_name(args.descriptor)  # Before any work.
    if args.solver is not None and args.solver not in available_solvers():
        raise UsageError(
            f"unknown or uninstalled solver {args.solver!r} "
            f"(choose from: {', '.join(available_solvers())})"
        )
    from .controllers.presets import LAWS
    from .law_options import parse_options

    specs = []
    for name in names:
        law = check_preset_name(name).law
        options = {}
        for flag, given, value in (
            ("--solver", args.solver is not None, ("solver", args.solver)),
            ("--no-feedforward", args.no_feedforward, ("feedforward", False)),
        ):
            if not given:
                continue
            if law != "qp":
                raise UsageError(f"{flag} applies to QP controllers only, not {name} ({law})")
            options[value[0]] = value[1]
        options.update(parse_options(LAWS[law], args.law_option, law_name=name))
        spec = ControllerSpec(name, args.descriptor, args.gain, tuple(options.items()))
        specs.append(spec)
    _check_builds(specs, scenario, _scene_spec(args))
    return specs


def _check_builds(specs, scenario, scene_spec) -> None:
    """Set the loop up once per law (scene contract, q0, target in view, options), so
    that bad input fails before any work."""
    from .sim import ClosedLoop

    scene = scene_spec.load(scenario)
    for spec in specs:
        loop = ClosedLoop(scenario, spec.factory(), scene, velocity_limit=scene_spec.velocity_limit)
        loop.close()


def _cmd_list(args) -> int:
    from .controllers.presets import LAWS, PRESETS
    from .controllers.qp import available_solvers
    from .exceptions import SceneError
    from .features import DESCRIPTOR_NAMES
    from .law_options import option_specs
    from .scenario import available_scenarios
    from .scene import load_scene
    from .scenes import available_scenes
    from .targets import TRAJECTORY_NAMES

    print("scenes (--scene; any MJCF file works too):")
    for name in available_scenes():
        for robot in ("arm", "free-camera"):
            try:
                scene = load_scene(name, robot=robot)
            except SceneError:
                continue
            what = "free camera" if robot == "free-camera" else f"{scene.size} joints"
            t = scene.target
            seen = f"sphere r = {t.radius} m" if t.kind == "sphere" else f"marker {t.size} m"
            print(f"  {name:22s} --robot {robot:12s} {what}, {seen}")
    print("scenarios:    " + ", ".join(available_scenarios()))
    print("descriptors:  " + ", ".join(DESCRIPTOR_NAMES))
    print("trajectories: " + ", ".join(TRAJECTORY_NAMES))
    print("QP solvers:   " + ", ".join(available_solvers()))
    print("controllers:")
    for p in PRESETS.values():
        print(
            f"  {p.name:15s} {p.law:15s} {p.descriptor:9s} gain {p.resolved_gain:g}  "
            f"{p.description}"
        )
    print("law options (--law-option KEY=VALUE; type = default):")
    for law, cls in LAWS.items():
        print(f"  {law}:")
        for spec in option_specs(cls):
            print(f"    {spec.describe()}")
    return 0


def _cmd_demo(args) -> int:
    import mujoco
    import numpy as np

    from .camera import optical_pose
    from .features import DESIRED_DEPTH_M
    from .rendering import EyeRenderer
    from .scene import load_scene

    scene = load_scene(args.scene or "sphere_tracking")
    names = scene.target.descriptor_names if args.descriptor is None else (args.descriptor,)
    descriptors = [scene.target.descriptor(n, DESIRED_DEPTH_M) for n in names]
    detect = scene.target.detector(scene.model)
    save = _writable_file(args.save) if args.save else None
    model = scene.model
    data = mujoco.MjData(model)
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    mujoco.mj_resetDataKeyframe(model, data, key) if key >= 0 else mujoco.mj_resetData(model, data)
    mujoco.mj_forward(model, data)
    rot, pos = optical_pose(model, data, scene.camera)
    # 0.8 m ahead, moved image right and up of the centre.
    target = model.body(scene.target_body).mocapid[0]
    data.mocap_pos[target] = pos + rot @ np.array([0.08, -0.05, 0.8])
    mujoco.mj_forward(model, data)
    with EyeRenderer(model, camera=scene.camera) as renderer:
        image = renderer.render(data)
        k = renderer.intrinsics
    print(f"eye camera {k.width}x{k.height}, f = {k.f:.2f} px, principal point ({k.cx}, {k.cy})")
    det = detect(image)
    if det is None:
        print(f"no {scene.target.kind} in view")
        return 1
    if scene.target.kind == "sphere":
        print(
            f"sphere: centre ({det.center[0]:.2f}, {det.center[1]:.2f}) px, radius "
            f"{det.radius:.2f} px, truncated {det.truncated}"
        )
    else:
        corners = np.array2string(np.asarray(det.corners), precision=2, separator=", ")
        print(
            f"marker {det.marker_id}: corners (TL, TR, BR, BL) px {corners}, partial {det.partial}"
        )
    unit = {"sphere": "sphere radii (s = P0 / R)", "pose": "m and rad", "2.5d": "px, -, rad"}
    for d in descriptors:
        s, s_star = d.features(det, k), d.desired(k)
        print(f"{d.name:9s} s  = {np.array2string(s, precision=3)} {unit.get(d.name, 'px')}")
        print(f"{'':9s} s* = {np.array2string(s_star, precision=3)}")
    if save is not None:
        import cv2

        from .overlay import draw_detection

        shown = descriptors[-1]  # Its points over the image: measured and desired.
        drawn = draw_detection(
            image,
            det,
            desired_points=shown.image_points(shown.desired(k), k),
            points=shown.image_points(shown.features(det, k), k),
        )
        cv2.imwrite(str(save), drawn[:, :, ::-1])
        print(f"image with the detection ({shown.name} points) saved to {save}")
    return 0


def _open_sink(args, app_id: str):
    if not (args.rrd or args.spawn or args.connect):
        return None
    from .recording import open_stream

    if args.rrd:
        _writable_file(args.rrd)
    return open_stream(app_id, rrd=args.rrd, spawn=args.spawn, connect=args.connect)


def _cmd_run(args) -> int:
    from .compare import print_table, run_controller
    from .progress import Progress

    scenario = _scenario(args)
    (spec,) = _specs([args.controller], args, scenario)
    metrics_path = _writable_file(args.metrics_json) if args.metrics_json else None
    stream = _open_sink(args, "qp_servo")
    bar = Progress(1, "steps", enabled=not args.quiet)
    scene = _scene_spec(args)
    if stream is None:
        result = run_controller(spec, scenario, progress=bar, scene=scene)
    else:
        from .compare import recorder_factory
        from .recording import close_stream

        try:
            observers = recorder_factory(stream, spec.name, "", args.image_every)
            result = run_controller(
                spec, scenario, observers, progress=bar, keep_images=True, scene=scene
            )
        finally:
            close_stream(stream)
    bar.close()
    print_table([result.metrics], args.format)
    if args.rrd:
        print(f"recording written to {args.rrd} (open it with: rerun {args.rrd})")
    if metrics_path is not None:
        metrics_path.write_text(json.dumps(result.metrics, indent=2) + "\n")
        print(f"metrics written to {metrics_path}")
    return 0


def _cmd_compare(args) -> int:
    from .compare import DEFAULT_CONTROLLERS, OUTPUTS, compare, print_table

    scenario = _scenario(args)
    names = (
        DEFAULT_CONTROLLERS
        if not args.controllers
        else [n.strip() for n in args.controllers.split(",") if n.strip()]
    )
    if not names:
        raise UsageError("--controllers names no controller")
    if len(set(names)) != len(names):
        raise UsageError("--controllers names a controller twice")
    specs = _specs(list(names), args, scenario)
    out = _writable_dir(args.out)
    runs = compare(
        specs,
        scenario,
        out,
        record=not args.no_rrd,
        jobs=args.jobs,
        image_every=args.image_every,
        show_progress=not args.quiet,
        scene=_scene_spec(args),
    )
    print_table([r.metrics for r in runs], args.format)
    written = [n for n in OUTPUTS if not (args.no_rrd and n.endswith(".rrd"))]
    print("wrote " + ", ".join(str(out / w) for w in written))
    return 0


def _cmd_sweep(args) -> int:
    from .sweep import command as sweep_command

    return sweep_command.main(args)


COMMANDS = {
    "list": _cmd_list,
    "demo": _cmd_demo,
    "run": _cmd_run,
    "compare": _cmd_compare,
    "sweep": _cmd_sweep,
}


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``qp-servo``; returns the exit code."""
    try:
        args = build_parser().parse_args(argv)
        return COMMANDS[args.command](args)
    except QpServoError as exc:
        print(f"qp-servo: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("qp-servo: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
