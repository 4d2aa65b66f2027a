"""``qp-servo calibrate``: acquire views in simulation, calibrate the intrinsics, calibrate
the hand-eye mount.

- ``collect``: the board added to a scene, the arm moved through varied views, the
  images and ``poses.json`` written (:func:`qp_servo.acquisition.collect_views`);
- ``intrinsics DIR --out FILE``: the camera's intrinsics and distortion from a folder's
  images (:func:`qp_servo.calibration.folder.folder_intrinsics`);
- ``hand-eye DIR --intrinsics FILE --out FILE``: the camera's mount from the images and
  ``poses.json`` (:func:`qp_servo.calibration.folder.folder_hand_eye`), written as the
  mount file ``run``, ``compare`` and the real-arm loop read (``--camera-mount``).

Every refusal (too few views or corners, mixed sizes, no board, degenerate motions, a
malformed file) ends with exit code 2 and one line. docs/calibration.md walks through
all three.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import numpy as np

from ..acquisition import TRUTH_INTRINSICS, TRUTH_MOUNT, collect_views
from ..acquisition.board_scene import DEFAULT_DISTANCE_M
from ..calibration.board import (
    DEFAULT_DICTIONARY,
    DEFAULT_MARKER_LENGTH_M,
    DEFAULT_SQUARE_LENGTH_M,
    DEFAULT_SQUARES,
    CalibrationBoard,
)
from ..calibration.dataset import POSES_FILE, load_poses
from ..calibration.errors import CalibrationError
from ..calibration.files import save_mount
from ..calibration.folder import FolderHandEye, FolderIntrinsics, folder_hand_eye, folder_intrinsics
from ..calibration.hand_eye import MAX_RESIDUAL_RMS_DEG, MAX_RESIDUAL_RMS_MM, METHODS
from ..calibration.intrinsics import MIN_VIEWS
from ..lens import Lens
from ..outputs.progress import Progress
from ..scene.contract import load_scene, scene_name
from ..targets import target_kind
from .args import (
    UsageError,
    add_scene_flags,
    distortion_values,
    integer,
    names,
    number,
    writable_dir,
    writable_file,
)


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``calibrate`` and its three commands to ``qp-servo``'s subparsers."""
    p = subparsers.add_parser(
        "calibrate",
        help="calibrate the camera: collect views, intrinsics, hand-eye mount",
        description="Camera calibration with a ChArUco board: simulated acquisition, "
        "intrinsics with lens distortion, and the hand-eye mount (docs/calibration.md).",
    )
    sub = p.add_subparsers(dest="calibrate_command", metavar="STEP", parser_class=type(p))
    collect = sub.add_parser(
        "collect",
        help="simulated acquisition: the board in a scene, images and poses.json",
        description="Add a ChArUco board to a scene, move the arm (or free camera) through "
        "varied views that keep the board in view, and write the images, poses.json and "
        "the simulation's truth (truth_intrinsics.json, truth_mount.json) to DIR. "
        "poses.json holds the flange site's pose (else the camera body's) in the fixed "
        "frame the arm's first joint hangs from: the arm's base body when the MJCF has "
        "one (the FR3 scenes' base), else world (sphere_tracking, the Panda and UR5e "
        "scenes, a free camera).",
    )
    collect.add_argument("--views", type=integer("--views", 1), required=True, help="views")
    collect.add_argument(
        "--distortion",
        type=distortion_values,
        metavar="K1,K2,P1,P2[,K3]",
        help="the lens the images are seen through (OpenCV's coefficients, default none; "
        "e.g. barrel distortion -0.25,0.08,0.001,-0.0005)",
    )
    collect.add_argument("--seed", type=integer("--seed"), default=0, help="seeds the poses")
    collect.add_argument(
        "--distance",
        type=number("--distance", 0.0),
        default=DEFAULT_DISTANCE_M,
        metavar="M",
        help="the board's distance from the camera at the start pose, m",
    )
    collect.add_argument(
        "--blur",
        type=number("--blur", 0.0, strict=False),
        default=0.0,
        metavar="PX",
        help="Gaussian lens blur (std, px) on each image",
    )
    collect.add_argument("--width", type=integer("--width", 16), help="image width px")
    collect.add_argument("--height", type=integer("--height", 16), help="image height px")
    collect.add_argument("--out", required=True, metavar="DIR", help="the folder to write")
    collect.add_argument("--quiet", action="store_true", help="no progress bar")
    add_collect_scene_flags(collect)
    add_board_flags(collect)

    intrinsics = sub.add_parser(
        "intrinsics",
        help="intrinsics and distortion from a folder of images",
        description="Detect the board in every image of DIR, calibrate the camera "
        "(cv2.calibrateCamera), report per-image errors and outliers, write FILE "
        "(.json: qp_servo's intrinsics file; .yaml/.yml/.xml: OpenCV's).",
    )
    intrinsics.add_argument("folder", metavar="DIR", help="folder of images")
    intrinsics.add_argument("--out", required=True, metavar="FILE", help="intrinsics file")
    intrinsics.add_argument(
        "--min-views",
        type=integer("--min-views", 3),
        default=MIN_VIEWS,
        metavar="N",
        help="fewest usable views",
    )
    intrinsics.add_argument("--fix-k3", action="store_true", help="hold k3 = 0 (narrow lenses)")
    add_board_flags(intrinsics)

    hand_eye = sub.add_parser(
        "hand-eye",
        help="the camera's mount from images and poses.json",
        description="Board poses from DIR's images through the intrinsics, paired with "
        "poses.json's robot poses, every cv2.calibrateHandEye method, their spread and "
        "residuals; writes the chosen mount to FILE (the --camera-mount file).",
    )
    hand_eye.add_argument("folder", metavar="DIR", help="folder of images and poses.json")
    hand_eye.add_argument(
        "--intrinsics", required=True, metavar="FILE", help="the camera's intrinsics file"
    )
    hand_eye.add_argument("--out", required=True, metavar="FILE", help="mount file (JSON)")
    hand_eye.add_argument(
        "--method",
        choices=["auto", *METHODS],
        default="auto",
        help="the method whose mount is written (auto: the smallest residual)",
    )
    hand_eye.add_argument(
        "--max-residual-mm",
        type=number("--max-residual-mm", 0.0),
        default=MAX_RESIDUAL_RMS_MM,
        metavar="MM",
        help="refuse a mount whose RMS AX = XB translation residual is larger "
        "(default %(default)g mm)",
    )
    hand_eye.add_argument(
        "--max-residual-deg",
        type=number("--max-residual-deg", 0.0),
        default=MAX_RESIDUAL_RMS_DEG,
        metavar="DEG",
        help="refuse a mount whose RMS rotation residual is larger (default %(default)g deg)",
    )
    add_board_flags(hand_eye)
    return p


def add_collect_scene_flags(p: argparse.ArgumentParser) -> None:
    """The scene flags ``collect`` reads (no scenario, no law: no velocity limit)."""
    defaults = target_kind("sphere").default_scenes
    add_scene_flags(
        p,
        scene_default=", or ".join(
            name if robot == "arm" else f"{name} with --robot {robot}"
            for robot, name in defaults.items()
        ),
        mover="carries the camera",
        velocity_limit=False,
    )


def add_board_flags(p: argparse.ArgumentParser) -> None:
    """The board's description (default: poses.json's board, else the default board)."""
    g = p.add_argument_group(
        "board (default: the folder's poses.json board, else "
        f"{DEFAULT_SQUARES[0]}x{DEFAULT_SQUARES[1]} squares of "
        f"{1000 * DEFAULT_SQUARE_LENGTH_M:g} mm, {1000 * DEFAULT_MARKER_LENGTH_M:g} mm "
        f"{DEFAULT_DICTIONARY} markers)"
    )
    g.add_argument("--squares", metavar="NXxNY", help="squares across x down, e.g. 12x9")
    g.add_argument("--square-mm", type=number("--square-mm", 0.0), help="square side, mm")
    g.add_argument("--marker-mm", type=number("--marker-mm", 0.0), help="marker side, mm")
    g.add_argument("--dictionary", help=f"ArUco dictionary, e.g. {DEFAULT_DICTIONARY}")
    g.add_argument(
        "--legacy-pattern", action="store_true", default=None, help="a pre-4.6 OpenCV board"
    )


def board_from_args(args: argparse.Namespace, folder: Path | None = None) -> CalibrationBoard:
    """The board of the flags; where none is given, the folder's ``poses.json`` board,
    else the default board.

    Raises:
        UsageError: A malformed ``--squares``.
        CalibrationError: A board that cannot be (marker larger than the square...).
    """
    base = CalibrationBoard()
    if folder is not None and (folder / POSES_FILE).is_file():
        recorded = load_poses(folder / POSES_FILE).board
        base = recorded if recorded is not None else base
    fields = {}
    if args.squares is not None:
        match = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", args.squares)
        if match is None:
            raise UsageError(f"--squares needs NXxNY (e.g. 12x9), got {args.squares!r}")
        fields["squares_x"], fields["squares_y"] = int(match[1]), int(match[2])
    if args.square_mm is not None:
        fields["square_length_m"] = args.square_mm / 1000.0
    if args.marker_mm is not None:
        fields["marker_length_m"] = args.marker_mm / 1000.0
    if args.dictionary is not None:
        fields["dictionary"] = args.dictionary
    if args.legacy_pattern is not None:
        fields["legacy_pattern"] = True
    values = {
        "squares_x": base.squares_x,
        "squares_y": base.squares_y,
        "square_length_m": base.square_length_m,
        "marker_length_m": base.marker_length_m,
        "dictionary": base.dictionary,
        "legacy_pattern": base.legacy_pattern,
    } | fields
    return CalibrationBoard(**values)


def _folder(text: str) -> Path:
    folder = Path(text)
    if not folder.is_dir():
        raise UsageError(f"{folder} is not a folder")
    return folder


def main(args: argparse.Namespace) -> int:
    """Run the command; its exit code."""
    if args.calibrate_command is None:
        raise UsageError("calibrate needs a step: collect, intrinsics or hand-eye")
    return {"collect": _collect, "intrinsics": _intrinsics, "hand-eye": _hand_eye}[
        args.calibrate_command
    ](args)


def _collect(args: argparse.Namespace) -> int:
    board = board_from_args(args)
    out = writable_dir(args.out)
    joints = None if args.joints is None else tuple(names("--joints", args.joints))
    scene = load_scene(
        scene_name(args.scene, None, args.robot),
        robot=args.robot,
        joints=joints,
        camera=args.camera,
        target_body=args.target_body,
    )
    if (args.width is None) != (args.height is None):
        raise UsageError("give both --width and --height, or neither")
    size = None if args.width is None else (args.width, args.height)
    bar = Progress(args.views, "views", enabled=not args.quiet)
    acquisition = collect_views(
        scene,
        args.views,
        out,
        distortion=args.distortion,
        seed=args.seed,
        board=board,
        blur_px=args.blur,
        distance_m=args.distance,
        size=size,
        progress=bar,
    )
    bar.close()
    lens = acquisition.lens
    print(
        f"{len(acquisition.images)} views of the board written to {out} "
        f"({acquisition.attempts} poses drawn; board corners in view: "
        f"{100 * acquisition.visible.min():.0f}-{100 * acquisition.visible.max():.0f} %)"
    )
    print(
        f"camera {lens.width}x{lens.height}, f {lens.fx:.3f} px, principal point "
        f"({lens.cx:g}, {lens.cy:g}) px, distortion {list(lens.distortion)}"
    )
    print(
        f"poses of {acquisition.parent} in {acquisition.base} (the fixed frame the arm's "
        f"first joint hangs from): {out / POSES_FILE}"
    )
    if acquisition.coverage is not None:
        print(f"{acquisition.coverage.summary()} (corners detected in the images)")
        if warning := acquisition.coverage.corner_warning():
            warn(warning)
    print(f"the simulation's truth: {out / TRUTH_INTRINSICS}, {out / TRUTH_MOUNT}")
    print(f"next: qp-servo calibrate intrinsics {out} --out {out / 'intrinsics.json'}")
    return 0


def _intrinsics(args: argparse.Namespace) -> int:
    folder = _folder(args.folder)
    out = writable_file(args.out, "--out")
    board = board_from_args(args, folder)
    found = folder_intrinsics(folder, board, min_views=args.min_views, fix_k3=args.fix_k3)
    print(intrinsics_report(found))
    result = found.result
    if result.coverage is not None and (warning := result.coverage.corner_warning()):
        warn(warning)
    lens = Lens(
        result.image_size[0],
        result.image_size[1],
        result.K[0, 0],
        result.K[1, 1],
        result.K[0, 2] + 0.5,
        result.K[1, 2] + 0.5,
        tuple(result.distortion),
    )
    lens.save(out, result.rms_px)
    print(f"intrinsics written to {out}")
    return 0


def intrinsics_report(found: FolderIntrinsics) -> str:
    """The intrinsics command's report: the summary, then one line per image."""
    result = found.result
    errors = dict(zip(result.view_names, result.view_errors_px, strict=True))
    lines = [result.summary(), "per image (corners found, RMS reprojection error):"]
    for name, corners in found.corners.items():
        if name in errors:
            rejected = len(result.rejected_corners.get(name, ()))
            note = " OUTLIER" if name in result.outliers else ""
            plural = "s" if rejected > 1 else ""
            note += f" ({rejected} corner{plural} rejected)" if rejected else ""
            lines.append(f"  {name:<24} {corners:4d} corners {errors[name]:7.3f} px{note}")
        else:
            lines.append(f"  {name:<24} {corners:4d} corners  skipped: {result.skipped[name]}")
    return "\n".join(lines)


def _hand_eye(args: argparse.Namespace) -> int:
    folder = _folder(args.folder)
    out = writable_file(args.out, "--out")
    lens = Lens.load(args.intrinsics)
    board = board_from_args(args, folder)
    found = folder_hand_eye(
        folder,
        lens.K_opencv,
        np.array(lens.distortion),
        lens.size,
        board,
        max_residual_mm=args.max_residual_mm,
        max_residual_deg=args.max_residual_deg,
    )
    result = found.result
    method = result.method if args.method == "auto" else args.method
    if method in result.failed_methods:
        raise CalibrationError(
            f"method {method} failed on these poses ({result.failed_methods[method]}); "
            f"use --method auto or one of {', '.join(result.estimates)}"
        )
    print(hand_eye_report(found))
    for name, message in result.failed_methods.items():
        warn(f"hand-eye method {name} left out: {message}")
    for name, reason in result.dropped.items():
        warn(f"dropped {name}: {reason}")
    save_mount(out, found.poses.parent, result.estimates[method].flange_T_camera)
    print(f"mount ({method}) of the camera in {found.poses.parent} written to {out}")
    return 0


def warn(message: str) -> None:
    """One warning line on stderr."""
    print(f"qp-servo: warning: {message}", file=sys.stderr)


def hand_eye_report(found: FolderHandEye) -> str:
    """The hand-eye command's report: the summary, then one line per view."""
    result = found.result
    lines = [
        f"{len(found.used)} views with a board pose, {len(found.skipped)} skipped, "
        f"{len(found.result.dropped)} dropped as outliers; "
        f"parent frame {found.poses.parent} in {found.poses.base}",
        result.summary(),
        "per view (board pose RMS reprojection error; the board's pose in the base "
        "from this view, against the mean):",
    ]
    for i, (name, board_pose) in enumerate(zip(found.used, found.board_poses, strict=True)):
        lines.append(
            f"  {name:<24} {board_pose.rms_px:6.3f} px  {result.pose_translation_mm[i]:7.3f} mm "
            f"{result.pose_rotation_deg[i]:7.4f} deg"
        )
    for name, reason in found.skipped.items():
        lines.append(f"  {name:<24} skipped: {reason}")
    return "\n".join(lines)
