"""``qp-servo demo``: render the eye camera once, detect the target, print every
descriptor's features (and save the image with the detection drawn on it)."""

from __future__ import annotations

import argparse

import cv2
import mujoco
import numpy as np

from ..camera import optical_pose
from ..exceptions import InvalidDescriptor
from ..laws.presets import wrong_target
from ..outputs.overlay import draw_detection
from ..rendering.renderer import EyeRenderer
from ..scene.contract import ROBOT_KINDS, load_scene, reset_to_home, scene_name
from ..targets.base import DESIRED_DEPTH_M
from ..targets.registry import check_descriptor_name
from .args import writable_file

#: Where the demo puts the target: in the optical frame at the start pose, m (0.8 m
#: ahead, moved right of and above the image centre, so the features are not zero).
DEMO_TARGET_OFFSET = (0.08, -0.05, DESIRED_DEPTH_M)


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``demo`` to ``qp-servo``'s subparsers."""
    p = subparsers.add_parser(
        "demo",
        help="render the eye camera once, detect the target, print its features",
        description="Render the eye camera at the scene's start pose with the target "
        "ahead, detect it, print every descriptor's features s and s*.",
    )
    p.add_argument("--descriptor", default=None, help="only this descriptor")
    p.add_argument(
        "--save",
        help="also save the image as PNG here, with the detection, the measured points "
        "(green dots) and the desired points (yellow rings) drawn",
    )
    p.add_argument(
        "--scene",
        help="built-in scene name or MJCF path (default: sphere_tracking, or "
        "free_camera_sphere with --robot free-camera)",
    )
    p.add_argument(
        "--robot",
        choices=ROBOT_KINDS,
        default=ROBOT_KINDS[0],
        help="what the scene's camera is on: the scene's arm, or a free-flying camera",
    )
    return p


def main(args: argparse.Namespace) -> int:
    """Run the command; exit code 1 if the target is not found."""
    if args.descriptor is not None:
        check_descriptor_name(args.descriptor)
    scene = load_scene(scene_name(args.scene, None, args.robot), robot=args.robot)
    names = scene.target.descriptor_names if args.descriptor is None else (args.descriptor,)
    if args.descriptor is not None and args.descriptor not in scene.target.descriptor_names:
        raise InvalidDescriptor(wrong_target(args.descriptor, scene.target, runs=False))
    descriptors = [scene.target.descriptor(n, DESIRED_DEPTH_M) for n in names]
    detect = scene.target.detector()
    save = writable_file(args.save, "--save") if args.save else None
    model = scene.model
    data = mujoco.MjData(model)
    reset_to_home(model, data)
    rot, pos = optical_pose(model, data, scene.camera)
    target = model.body(scene.target_body).mocapid[0]
    data.mocap_pos[target] = pos + rot @ np.array(DEMO_TARGET_OFFSET)
    mujoco.mj_forward(model, data)
    with EyeRenderer(model, camera=scene.camera) as renderer:
        image = renderer.render(data)
        k = renderer.intrinsics
    print(f"eye camera {k.width}x{k.height}, f = {k.f:.2f} px, principal point ({k.cx}, {k.cy})")
    det = detect(image)
    if det is None:
        print(f"no {scene.target.kind} in view")
        return 1
    print(f"{scene.target.kind}: {det.summary()}")
    for d in descriptors:
        s, s_star = d.features(det, k), d.desired(k)
        units = ", ".join(dict.fromkeys(d.feature_units))
        print(f"{d.name:9s} s  = {np.array2string(s, precision=3)} ({units})")
        print(f"{'':9s} s* = {np.array2string(s_star, precision=3)}")
    if save is not None:
        shown = descriptors[-1]  # Its points over the image: measured and desired.
        drawn = draw_detection(
            image,
            det,
            desired_points=shown.image_points(shown.desired(k), k),
            points=shown.image_points(shown.features(det, k), k),
        )
        cv2.imwrite(str(save), drawn[:, :, ::-1])
        print(
            f"image with the detection saved to {save}: green dots, the {shown.name} "
            "features measured; yellow rings, the desired ones"
        )
    return 0
