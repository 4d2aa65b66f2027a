"""TODO."""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

from ..exceptions import QpServoError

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
    from ..laws.options import InvalidLawOption, split_option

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
    from ..runs.episode import SceneSpec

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
    from ..targets.registry import all_descriptor_names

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
    from ..outputs.table import FORMATS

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


def _scenario(args):
    from ..scenario import load_scenario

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
    from ..laws.presets import check_preset_name
    from ..laws.qp.backends import available_solvers
    from ..runs.episode import ControllerSpec
    from ..targets.registry import check_descriptor_name

    if args.descriptor is not None:
        check_descriptor_name(args.descriptor)  # Before any work.
    if args.solver is not None and args.solver not in available_solvers():
        raise UsageError(
            f"unknown or uninstalled solver {args.solver!r} "
            f"(choose from: {', '.join(available_solvers())})"
        )
    from ..laws.options import parse_options
    from ..laws.presets import LAWS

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
    from ..loop.closed_loop import ClosedLoop

    scene = scene_spec.load(scenario)
    for spec in specs:
        loop = ClosedLoop(scenario, spec.factory(), scene, velocity_limit=scene_spec.velocity_limit)
        loop.close()


def _open_sink(args, app_id: str):
    if not (args.rrd or args.spawn or args.connect):
        return None
    from ..recording import open_stream

    if args.rrd:
        _writable_file(args.rrd)
    return open_stream(app_id, rrd=args.rrd, spawn=args.spawn, connect=args.connect)
