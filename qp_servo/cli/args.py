"""Argument helpers shared by the ``qp-servo`` commands.

Everything here turns command-line text into the library's own objects (a
:class:`~qp_servo.scenario.Scenario`, :class:`~qp_servo.runs.episode.ControllerSpec`
and :class:`~qp_servo.runs.episode.SceneSpec`) or checks an output path, and raises
:class:`UsageError` (or another :class:`~qp_servo.exceptions.QpServoError`) with one
line: the commands turn it into exit code 2 before any work starts.
"""

from __future__ import annotations

import argparse
import math
import os
import re
from collections.abc import Sequence
from pathlib import Path

from ..calibration.files import MountRecord, load_mount
from ..exceptions import QpServoError
from ..laws.presets import LAWS, check_preset_name
from ..laws.qp.settings import QPSettings
from ..lens import Lens
from ..loop.simulated_loop import SimulatedLoop
from ..outputs.table import FORMATS
from ..recording import FILE_IMAGE_RATE_HZ, open_stream
from ..runs.episode import ControllerSpec, SceneSpec
from ..scenario import MAX_DURATION_S, RATE_RANGE_HZ, VISIONS, Scenario, load_scenario
from ..scene.contract import ROBOT_KINDS
from ..targets.registry import all_descriptor_names, check_descriptor_name


class UsageError(QpServoError):
    """A command-line argument is invalid."""


class HelpFormatter(argparse.HelpFormatter):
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


#: A value, not an option, though it starts with ``-``: a number or a comma-separated
#: list of numbers (``--distortion -0.18,0.05,0,0``, ``--q0 -0.5,1,0``).
NEGATIVE_VALUE = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?(,[^,]*)*$")


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (:class:`UsageError`, exit 2) instead of usage +
    error, help that shows defaults, and values that start with a minus sign after a
    space (:data:`NEGATIVE_VALUE`)."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)
        # argparse takes "-0.18,0.05" for an option (its negative-number pattern has no
        # lists) and asks for the "=" form; no option of ours looks like a number, so a
        # word that does is the value of the option before it.
        self._negative_number_matcher = NEGATIVE_VALUE

    def error(self, message: str):  # type: ignore[override]
        raise UsageError(message)


def number(flag: str, minimum: float | None = None, strict: bool = True, maximum=None):
    """An argparse type: a finite number, > ``minimum`` (>= if not ``strict``) and
    < ``maximum``."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} must be a number, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{flag} must be finite, got {text!r}")
        if minimum is not None and (value <= minimum if strict else value < minimum):
            op = ">" if strict else ">="
            raise argparse.ArgumentTypeError(f"{flag} must be {op} {minimum:g}, got {text}")
        if maximum is not None and value >= maximum:
            raise argparse.ArgumentTypeError(f"{flag} must be < {maximum:g}, got {text}")
        return value

    parse.__name__ = flag
    return parse


def integer(flag: str, minimum: int = 0):
    """An argparse type: a whole number >= ``minimum``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{flag} must be a whole number, got {text!r}"
            ) from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{flag} must be >= {minimum}, got {text}")
        return value

    parse.__name__ = flag
    return parse


def joint_values(text: str) -> tuple[float, ...]:
    """``--q0 a,b,c``: comma-separated finite numbers."""
    parts = [p.strip() for p in text.split(",")]
    if not text.strip() or any(not p for p in parts):
        raise argparse.ArgumentTypeError(
            f"--q0 needs comma-separated joint positions, got {text!r}"
        )
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--q0 values must be numbers, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError("--q0 values must be finite")
    return values


def distortion_values(text: str) -> tuple[float, ...]:
    """``--distortion k1,k2,p1,p2[,k3]``: OpenCV's 4 or 5 coefficients."""
    parts = [p.strip() for p in text.split(",")]
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--distortion needs numbers k1,k2,p1,p2[,k3], got {text!r}"
        ) from None
    if len(values) not in (4, 5):
        raise argparse.ArgumentTypeError(
            f"--distortion needs 4 or 5 numbers k1,k2,p1,p2[,k3], got {len(values)}"
        )
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError("--distortion values must be finite")
    return values


def names(flag: str, text: str) -> list[str]:
    """A comma-separated list of names, none empty and none twice.

    Raises:
        UsageError: An empty list or item (``qp,,paper-a``), or a name twice.
    """
    items = [n.strip() for n in text.split(",")]
    if not text.strip():
        raise UsageError(f"{flag} names nothing")
    if any(not n for n in items):
        raise UsageError(f"{flag} has an empty name in {text!r}")
    twice = [n for n in items if items.count(n) > 1]
    if twice:
        raise UsageError(f"{flag} names {twice[0]} twice")
    return items


def law_option(text: str) -> tuple[str, str]:
    """``--law-option KEY=VALUE``, the value kept as text: it is typed by the law's
    settings (:mod:`qp_servo.laws.settings`) in :func:`controller_specs`."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip() or not raw.strip():
        raise argparse.ArgumentTypeError(f"--law-option needs KEY=VALUE, got {text!r}")
    return key.strip(), raw.strip()


def writable_file(path: str, flag: str = "output") -> Path:
    """Check that an output file can be written (opened for appending, then left as it
    was), before any long work starts.

    Raises:
        UsageError: A directory, a missing directory, or a file that cannot be opened.
    """
    p = Path(path)
    if p.is_dir():
        raise UsageError(f"{flag} {p} is a directory")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError(f"{flag} {p}: directory {parent} does not exist")
    existed = p.exists()
    try:
        with p.open("ab"):
            pass
    except OSError as exc:
        raise UsageError(f"cannot write {flag} {p}: {exc.strerror or exc}") from None
    if not existed:
        p.unlink(missing_ok=True)
    return p


def writable_dir(path: str, flag: str = "--out", create: bool = True) -> Path:
    """Check that an output directory can be created and written; create it, or (with
    ``create=False``) leave it for the command to create when its first output comes.

    Raises:
        UsageError: A file in the way, or a directory that cannot be made or written.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UsageError(f"{flag} is not a directory: {p}")
    if not create and not p.exists():
        ancestor = p.absolute().parent
        while not ancestor.exists():
            ancestor = ancestor.parent
        if not ancestor.is_dir() or not os.access(ancestor, os.W_OK | os.X_OK):
            raise UsageError(f"cannot create output directory {p}: {ancestor} is not writable")
        return p
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot create output directory {p}: {exc.strerror}") from None
    if not os.access(p, os.W_OK):
        raise UsageError(f"cannot write to output directory {p}")
    return p


def add_scenario_flags(p: argparse.ArgumentParser) -> None:
    """``--scenario`` and the flags that override a scenario's fields."""
    g = p.add_argument_group("scenario (flags override the scenario file's fields)")
    g.add_argument("--scenario", default="circle", help="scenario name or TOML path")
    g.add_argument("--trajectory", help="target trajectory NAME[:key=value,...]")
    g.add_argument(
        "--duration",
        type=number("--duration", 0.0),
        help=f"simulated seconds (at most {MAX_DURATION_S:g})",
    )
    g.add_argument(
        "--rate",
        type=number("--rate", 0.0),
        help=f"camera/control rate in Hz ({RATE_RANGE_HZ[0]:g} to {RATE_RANGE_HZ[1]:g})",
    )
    g.add_argument("--seed", type=integer("--seed"), help="random seed (noise, drops)")
    g.add_argument(
        "--q0", type=joint_values, help="start joint positions a,b,c,... (default: keyframe home)"
    )
    g.add_argument(
        "--kinematic",
        action="store_true",
        default=None,
        help="integrate commanded velocities exactly instead of dynamics",
    )
    g.add_argument(
        "--vision",
        choices=VISIONS,
        help="rendered: render the eye and detect the target (default); exact: the exact "
        "projection of the target's geometry, no renderer (the same faults apply)",
    )
    g.add_argument(
        "--pixel-noise",
        type=number("--pixel-noise", 0.0, strict=False),
        metavar="PX",
        help="Gaussian noise (std, px) on the detections",
    )
    g.add_argument(
        "--latency-steps",
        type=integer("--latency-steps"),
        metavar="K",
        help="detections reach the law K control steps late",
    )
    g.add_argument(
        "--drop-frames",
        type=number("--drop-frames", 0.0, False, 1.0),
        metavar="P",
        help="probability that a frame is lost",
    )
    g.add_argument("--width", type=integer("--width", 16), help="image width px")
    g.add_argument("--height", type=integer("--height", 16), help="image height px")
    g.add_argument("--fovy", type=number("--fovy", 0.0, maximum=180.0), help="deg")
    g.add_argument(
        "--distortion",
        type=distortion_values,
        metavar="K1,K2,P1,P2[,K3]",
        help="render the eye through this lens (OpenCV's coefficients, e.g. barrel "
        "distortion -0.25,0.08,0,0); the law sees it only through --intrinsics",
    )


def add_calibration_flags(p: argparse.ArgumentParser) -> None:
    """``--intrinsics`` and ``--camera-mount``: what the law believes of its camera
    (``qp-servo calibrate`` writes both files), in simulation and on a real arm."""
    g = p.add_argument_group(
        "camera calibration (what the law believes of its camera; a simulation keeps the truth)"
    )
    g.add_argument(
        "--intrinsics",
        metavar="FILE",
        help="the camera's calibration (intrinsics JSON or OpenCV YAML): the law's pinhole, "
        "detections undistorted through it",
    )
    g.add_argument(
        "--camera-mount",
        metavar="FILE",
        help="the camera's mount (JSON: optical frame in a site or body of the arm): the "
        "law's model of the arm carries the camera there",
    )


def calibration_from_args(args: argparse.Namespace) -> tuple[Lens | None, MountRecord | None]:
    """The files of :func:`add_calibration_flags`, read (None where not given): for the
    wall-clock loop, whose calibration is no scenario's.

    Raises:
        CalibrationError: A file that cannot be read or is malformed (one line).
    """
    lens = None if args.intrinsics is None else Lens.load(args.intrinsics)
    mount = None if args.camera_mount is None else load_mount(args.camera_mount)
    return lens, mount


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """The scenario named by ``--scenario`` with the flags' overrides (the calibration
    flags included, where the command has them)."""
    scenario = load_scenario(args.scenario)
    return scenario.with_overrides(
        distortion=args.distortion,
        intrinsics=getattr(args, "intrinsics", None),
        camera_mount=getattr(args, "camera_mount", None),
        trajectory=args.trajectory,
        duration_s=args.duration,
        rate_hz=args.rate,
        seed=args.seed,
        q0=args.q0,
        kinematic=args.kinematic,
        vision=args.vision,
        pixel_noise_px=args.pixel_noise,
        latency_steps=args.latency_steps,
        drop_frames=args.drop_frames,
        width=args.width,
        height=args.height,
        fovy_deg=args.fovy,
    )


def add_scene_flags(
    p: argparse.ArgumentParser,
    *,
    scene_default: str = "the scenario's, else sphere_tracking, or free_camera_sphere with "
    "--robot free-camera",
    mover: str = "the law moves",
    velocity_limit: bool = True,
) -> None:
    """``--scene`` and the scene contract's overrides: ``scene_default`` says which scene
    the command takes without ``--scene``, ``mover`` what ``--robot`` chooses, and
    ``velocity_limit`` whether the command takes ``--velocity-limit`` (a law's bound)."""
    g = p.add_argument_group("scene (any MJCF file; see the README's scene contract)")
    g.add_argument("--scene", help=f"built-in scene name or MJCF path (default {scene_default})")
    g.add_argument(
        "--robot",
        choices=ROBOT_KINDS,
        default="arm",
        help=f"what {mover}: the scene's arm, or a free-flying camera",
    )
    g.add_argument("--joints", help="controlled joints a,b,c (default: every hinge/slide)")
    g.add_argument("--camera", default="eye", help="the eye camera's name")
    g.add_argument("--target-body", default="target", help="the target's mocap body")
    if velocity_limit:
        g.add_argument(
            "--velocity-limit",
            type=number("--velocity-limit", 0.0),
            help="kinematic mode: bound (rad/s) of joints whose actuator has no ctrlrange; "
            "free camera: bound on each linear velocity, m/s (default 1)",
        )


def scene_spec(args: argparse.Namespace) -> SceneSpec:
    """The :class:`~qp_servo.runs.episode.SceneSpec` of the scene flags."""
    joints = None if args.joints is None else tuple(names("--joints", args.joints))
    return SceneSpec(
        args.scene, args.robot, joints, args.camera, args.target_body, args.velocity_limit
    )


def add_controller_flags(p: argparse.ArgumentParser) -> None:
    """``--descriptor``, ``--gain``, ``--solver``, ``--no-feedforward``, ``--law-option``."""
    g = p.add_argument_group("controller overrides")
    g.add_argument(
        "--descriptor",
        help=f"{', '.join(all_descriptor_names())} (the target's kind decides which apply)",
    )
    g.add_argument(
        "--gain",
        type=number("--gain", 0.0),
        help="the law's gain: lambda in 1/s (below 2/T, T the control period: the sampled "
        "loop diverges at lambda T >= 2; below 1/T it does not overshoot), or k_rr per px "
        "for resolved rates",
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
        type=law_option,
        help="a law setting, repeatable (e.g. smoothness=100, visibility_margin_px=none); "
        "`qp-servo list` names them with their types and ranges",
    )


def controller_specs(
    presets: Sequence[str], args: argparse.Namespace, scenario: Scenario
) -> list[ControllerSpec]:
    """One :class:`~qp_servo.runs.episode.ControllerSpec` per preset, with the controller
    flags applied and typed (:func:`typed_controller_specs`), each checked by building
    its loop once (:func:`check_builds`).

    Raises:
        QpServoError: An unknown preset or descriptor, a flag that does not apply to a
            preset's law, a bad setting, or a loop that cannot be set up.
    """
    specs = typed_controller_specs(presets, args)
    check_builds(specs, scenario, scene_spec(args))
    return specs


def typed_controller_specs(
    presets: Sequence[str], args: argparse.Namespace
) -> list[ControllerSpec]:
    """One :class:`~qp_servo.runs.episode.ControllerSpec` per preset, with the controller
    flags (:func:`add_controller_flags`) applied and typed; not built.

    Raises:
        QpServoError: An unknown preset or descriptor, a flag that does not apply to a
            preset's law, or a bad setting.
    """
    if args.descriptor is not None:
        check_descriptor_name(args.descriptor)
    if args.solver is not None:
        QPSettings(solver=args.solver)  # The settings' own check names the solvers.
    specs = []
    for name in presets:
        preset = check_preset_name(name)
        options = {}
        for flag, given, key, value in (
            ("--solver", args.solver is not None, "solver", args.solver),
            ("--no-feedforward", args.no_feedforward, "feedforward", False),
        ):
            if not given:
                continue
            if "solver" not in {s.name for s in LAWS[preset.law].SETTINGS.specs()}:
                raise UsageError(f"{flag} applies to QP controllers only, not {name}")
            options[key] = value
        options.update(LAWS[preset.law].SETTINGS.parse_text(args.law_option, law=name))
        preset.with_changes(args.gain, **options)  # Checked now: before any work.
        specs.append(ControllerSpec(name, args.descriptor, args.gain, tuple(options.items())))
    return specs


def check_builds(specs: Sequence[ControllerSpec], scenario: Scenario, scene: SceneSpec) -> None:
    """Set the loop up once per law (scene contract, q0, target in view, settings), so
    that bad input fails before any work."""
    loaded = scene.load(scenario)
    for spec in specs:
        SimulatedLoop(scenario, spec.factory(), loaded, velocity_limit=scene.velocity_limit).close()


def add_image_every(p) -> None:
    """``--image-every N``, shared by ``run`` and ``compare``."""
    p.add_argument(
        "--image-every",
        type=integer("--image-every", 1),
        default=None,
        metavar="N",
        help="log the camera image every N steps, as given (default: every step to a "
        f"viewer, at most {FILE_IMAGE_RATE_HZ:g} images per simulated second to a file)",
    )


def add_format(p) -> None:
    """``--format``, shared by ``run`` and ``compare``."""
    p.add_argument(
        "--format",
        choices=FORMATS,
        default="text",
        help="how the metrics table is printed: aligned text (100 columns), markdown, csv or json",
    )


def add_recording_flags(p: argparse.ArgumentParser) -> None:
    """``--rrd``, ``--spawn``, ``--connect`` and ``--image-every``."""
    g = p.add_argument_group("recording (Rerun); without a sink nothing is recorded")
    g.add_argument("--rrd", help="save the recording to this .rrd file")
    g.add_argument("--spawn", action="store_true", help="start a Rerun viewer")
    g.add_argument("--connect", metavar="URL", help="stream to a running viewer")
    add_image_every(g)


def open_sink(args: argparse.Namespace, app_id: str = "qp_servo"):
    """The recording stream of the recording flags (checked before the run), or None."""
    if not (args.rrd or args.spawn or args.connect):
        return None
    if args.rrd:
        writable_file(args.rrd, "--rrd")
    return open_stream(app_id, rrd=args.rrd, spawn=args.spawn, connect=args.connect)
