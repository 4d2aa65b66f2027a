"""What each part of the eye's render costs: the buffer, culling, the floor.

The eye camera of the reference scene (``sphere_tracking``) at home, 640x480, rendered
by five renderers, each with its own GL context, in alternating blocks of 25 frames
(the first frame of a block, which switches contexts, is not counted):

- ``mujoco.Renderer``: every geom, in the model's own buffer (1280x960);
- ``EyeRenderer(cull=False)``: every geom, in a buffer of the image's size;
- ``EyeRenderer()``: that buffer, out-of-view geoms culled (the loop's renderer);
- the same with the floor drawn in quads of 0.05 m (the scenes' former floor);
- the same with the floor untextured (what its checker texture costs).

Reported per renderer: the median wall time and the mean CPU time of the process per
frame (Mesa rasterises on its own threads, so CPU can exceed wall). Also the time of
the culling test alone, the detector's time on the frame (``SphereDetector``, region
of interest), and how far the former floor's pixels are from today's.

Usage::

    python benchmarks/render_cost.py [--frames 300] [--json out.json] [--quick]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
from machine import code_state, machine_info, write_json

from qp_servo.camera import CameraIntrinsics, optical_pose
from qp_servo.rendering.culling import cull_geoms
from qp_servo.rendering.renderer import EyeRenderer
from qp_servo.scene.contract import load_scene
from qp_servo.targets.sphere.detection import SphereDetector

BLOCK = 25
FORMER_FLOOR_QUAD_M = 0.05


def _home(scene):
    import mujoco

    model, data = scene.model, mujoco.MjData(scene.model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    return model, data


def _variants(width: int, height: int):
    """(name, render function, close function) of each renderer, and the reference
    scene's model, data and scene. (mujoco is imported here, after qp_servo has chosen
    the headless backend.)"""
    import mujoco

    out = []
    scene = load_scene("sphere_tracking")
    model, data = _home(scene)
    plain = mujoco.Renderer(model, height=height, width=width)

    def render_plain():
        plain.update_scene(data, camera=scene.camera)
        return plain.render()

    out.append(("mujoco.Renderer (all geoms, 1280x960 buffer)", render_plain, plain.close))
    for name, cull in (("EyeRenderer(cull=False)", False), ("EyeRenderer() (culled)", True)):
        eye = EyeRenderer(model, width, height, camera=scene.camera, cull=cull)
        out.append((name, lambda eye=eye: eye.render(data), eye.close))
    former = load_scene("sphere_tracking")
    former_model, former_data = _home(former)
    former_model.geom_size[former_model.geom("floor").id, 2] = FORMER_FLOOR_QUAD_M
    eye = EyeRenderer(former_model, width, height, camera=former.camera)
    out.append(
        (f"culled, floor quads {FORMER_FLOOR_QUAD_M} m", lambda: eye.render(former_data), eye.close)
    )
    flat = load_scene("sphere_tracking")
    flat_model, flat_data = _home(flat)
    floor = flat_model.geom("floor").id
    flat_model.geom_matid[floor] = -1
    flat_model.geom_rgba[floor] = (0.39, 0.41, 0.43, 1.0)
    flat_eye = EyeRenderer(flat_model, width, height, camera=flat.camera)
    out.append(("culled, floor untextured", lambda: flat_eye.render(flat_data), flat_eye.close))
    return out, (model, data, scene)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--frames", type=int, default=300, help="frames per renderer (300)")
    parser.add_argument("--quick", action="store_true", help="50 frames per renderer")
    parser.add_argument("--json", metavar="PATH", help="write the results as JSON")
    args = parser.parse_args(argv)
    frames = 50 if args.quick and args.frames == 300 else args.frames
    if frames < 1:
        parser.error("--frames must be >= 1")
    import mujoco

    variants, (model, data, scene) = _variants(640, 480)
    wall = {name: [] for name, _, _ in variants}
    cpu = {name: [] for name, _, _ in variants}
    images = {}
    try:
        for _ in range(max(1, -(-frames // BLOCK))):
            for name, render, _ in variants:
                images[name] = render()  # Switches to this context: not counted.
                c0 = time.process_time()
                for _ in range(BLOCK):
                    t0 = time.perf_counter()
                    render()
                    wall[name].append(time.perf_counter() - t0)
                cpu[name].append((time.process_time() - c0) / BLOCK)
        # The culling test alone, and the detector on the frame.
        eye = EyeRenderer(model, 640, 480, camera=scene.camera)
        frame = eye.render(data)
        eye.close()
        updater = mujoco.Renderer(model, height=480, width=640)  # Its public ``scene``.
        rotation, position = optical_pose(model, data, scene.camera)
        intrinsics = CameraIntrinsics.from_model(model, scene.camera, 640, 480)
        cull_s = []
        try:
            for _ in range(200):
                updater.update_scene(data, camera=scene.camera)
                t0 = time.perf_counter()
                culled = cull_geoms(updater.scene, rotation, position, intrinsics)
                cull_s.append(time.perf_counter() - t0)
            drawn = updater.scene.ngeom  # The scene's geoms: the model's and its sites.
        finally:
            updater.close()
        detector = SphereDetector()
        detector(frame)  # The first frame is segmented whole.
        detect_s = []
        for _ in range(200):
            t0 = time.perf_counter()
            detector(frame)
            detect_s.append(time.perf_counter() - t0)
    finally:
        for _, _, close in variants:
            close()
    names = [name for name, _, _ in variants]
    today = images[names[2]].astype(int)
    former = images[names[3]].astype(int)
    floor_diff = np.abs(former - today)
    report = {
        "frames": len(wall[names[0]]),
        "renderers": {
            name: {
                "wall_us_median": float(np.median(wall[name]) * 1e6),
                "cpu_us_mean": float(np.mean(cpu[name]) * 1e6),
            }
            for name in names
        },
        "culled_geoms": int(culled),
        "scene_geoms": int(drawn),
        "cull_test_us_median": float(np.median(cull_s) * 1e6),
        "detector_roi_us_median": float(np.median(detect_s) * 1e6),
        "former_floor_pixel_diff_max": int(floor_diff.max()),
        "former_floor_pixel_diff_mean": float(floor_diff.mean()),
        "plain_equals_culled": bool(np.array_equal(images[names[0]], images[names[2]])),
        "machine": machine_info(),
        "code": code_state(),
    }
    lines = [
        f"Eye camera at home, 640x480, {report['frames']} frames each "
        f"(MUJOCO_GL={os.environ.get('MUJOCO_GL')}).",
        "",
        "| renderer | wall µs (median) | CPU µs (mean) |",
        "|---|---:|---:|",
    ]
    for name in names:
        r = report["renderers"][name]
        lines.append(f"| {name} | {r['wall_us_median']:.0f} | {r['cpu_us_mean']:.0f} |")
    lines += [
        "",
        f"Culled {report['culled_geoms']} of the scene's {report['scene_geoms']} geoms "
        "(the model's and its sites); the culling test "
        f"{report['cull_test_us_median']:.1f} µs; the detector (region of interest) "
        f"{report['detector_roi_us_median']:.1f} µs. Former floor against today's: "
        f"max {report['former_floor_pixel_diff_max']} grey levels, mean "
        f"{report['former_floor_pixel_diff_mean']:.3f}. mujoco.Renderer's image equals "
        f"the culled one: {report['plain_equals_culled']}.",
    ]
    print("\n".join(lines))
    if args.json:
        write_json(args.json, report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
