"""How fast the eye camera renders and the sphere detector runs, per frame.

Three measurements on the tracking scene at the keyframe ``qn``, with the sphere
moving on a Lissajous path in front of the camera (depth 0.5-1.3 m, all over the
image) so that every frame differs:

- render: ``EyeRenderer.render`` (scene update, draw, read-back);
- detect: ``detect_sphere`` on frames rendered beforehand;
- render+detect: both, as the control loop does them.

Each prints the median and 90th percentile time per frame in ms and the frame rate
from the median, as a markdown table; ``--json PATH`` also writes them as JSON.

Usage::

    python benchmarks/vision_rate.py            # 300 frames at 640x480
    python benchmarks/vision_rate.py --quick    # 50 frames
    python benchmarks/vision_rate.py --frames 1000 --width 1280 --height 960 --json out.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # Before mujoco is first imported.
try:
    import qp_servo
except ImportError:  # Run from a source checkout without installing the package.
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    import qp_servo

import cv2  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from qp_servo.camera import optical_pose
from qp_servo.rendering.renderer import EyeRenderer, _backend_in_use  # noqa: E402
from qp_servo.scene.files import load_model  # noqa: E402
from qp_servo.targets.sphere.detection import detect_sphere  # noqa: E402
from qp_servo.targets.sphere.geometry import sphere_image  # noqa: E402

RADIUS = 0.05  # m, the target sphere.
WARMUP = 5  # Untimed frames before each measurement.
DETECT_POOL = 50  # Distinct pre-rendered frames cycled through by the detect run.


def sphere_path(frames: int) -> np.ndarray:
    """Sphere centres in the optical frame (m), shape (frames, 3): a Lissajous path
    at depths 0.5-1.3 m spanning most of the image, above the floor at qn."""
    t = np.linspace(0.0, 2.0 * np.pi, frames, endpoint=False)
    z = 0.9 + 0.4 * np.sin(3.0 * t)
    xn = 0.55 * np.sin(t)
    yn = 0.1 + 0.25 * np.sin(2.0 * t + 0.5)  # Image down is world down at qn.
    return np.column_stack([xn * z, yn * z, z])


def stats(seconds: list[float]) -> dict[str, float]:
    ms = np.asarray(seconds) * 1e3
    median = float(np.median(ms))
    return {
        "median_ms": median,
        "p90_ms": float(np.percentile(ms, 90)),
        "fps": 1e3 / median,
        "frames": len(ms),
    }


def run(frames: int, width: int, height: int) -> dict:
    model = load_model("sphere_tracking")
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("qn").id)
    mujoco.mj_forward(model, data)
    rotation, position = optical_pose(model, data)
    mocap = int(model.body_mocapid[model.body("target").id])
    path = sphere_path(frames + WARMUP)

    def place(i: int) -> None:
        data.mocap_pos[mocap] = rotation @ path[i % len(path)] + position
        mujoco.mj_kinematics(model, data)

    render_s, detect_s, both_s = [], [], []
    errors, missed = [], 0
    with EyeRenderer(model, width=width, height=height) as eye:
        pool = []
        for i in range(frames + WARMUP):
            place(i)
            start = time.perf_counter()
            image = eye.render(data)
            if i >= WARMUP:
                render_s.append(time.perf_counter() - start)
            if len(pool) < DETECT_POOL:
                pool.append((image, path[i]))

        for i in range(frames + WARMUP):
            image, _ = pool[i % len(pool)]
            start = time.perf_counter()
            detect_sphere(image)
            if i >= WARMUP:
                detect_s.append(time.perf_counter() - start)

        for i in range(frames + WARMUP):
            place(i)
            start = time.perf_counter()
            det = detect_sphere(eye.render(data))
            elapsed = time.perf_counter() - start
            if i < WARMUP:
                continue
            both_s.append(elapsed)
            truth = sphere_image(path[i], RADIUS, eye.intrinsics)
            if det is None:
                missed += 1
            elif not det.truncated:
                errors.append(
                    (np.linalg.norm(det.center - truth.center), abs(det.radius - truth.radius))
                )

    errors = np.asarray(errors).reshape(-1, 2)
    return {
        "width": width,
        "height": height,
        "frames": frames,
        "results": {
            "render": stats(render_s),
            "detect": stats(detect_s),
            "render+detect": stats(both_s),
        },
        "accuracy": {
            "whole_views": len(errors),
            "missed": missed,
            "max_center_error_px": float(errors[:, 0].max()) if len(errors) else None,
            "max_radius_error_px": float(errors[:, 1].max()) if len(errors) else None,
        },
        "environment": {
            "MUJOCO_GL": os.environ.get("MUJOCO_GL"),
            "backend": _backend_in_use(),
            "mujoco": mujoco.__version__,
            "opencv": cv2.__version__,
            "numpy": np.__version__,
            "qp_servo": qp_servo.__version__,
            "python": platform.python_version(),
            "machine": platform.machine(),
            "cpus": os.cpu_count(),
            "opencv_threads": cv2.getNumThreads(),
        },
    }


def markdown(report: dict) -> str:
    lines = [
        f"Vision rate at {report['width']}x{report['height']}, {report['frames']} frames "
        f"(MuJoCo {report['environment']['mujoco']}, backend "
        f"{report['environment']['backend']}, OpenCV {report['environment']['opencv']})",
        "",
        "| stage | median (ms) | p90 (ms) | fps (median) |",
        "|---|---:|---:|---:|",
    ]
    for name, row in report["results"].items():
        lines.append(
            f"| {name} | {row['median_ms']:.2f} | {row['p90_ms']:.2f} | {row['fps']:.0f} |"
        )
    acc = report["accuracy"]
    if acc["whole_views"]:
        lines += [
            "",
            f"Accuracy over {acc['whole_views']} whole views ({acc['missed']} missed): centre "
            f"<= {acc['max_center_error_px']:.3f} px, radius <= "
            f"{acc['max_radius_error_px']:.3f} px of the exact sphere image.",
        ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description="Time eye-camera rendering and sphere detection per frame."
    )
    parser.add_argument("--frames", type=int, default=300, help="frames per measurement")
    parser.add_argument("--quick", action="store_true", help="50 frames (overrides --frames)")
    parser.add_argument("--width", type=int, default=640, help="image width in px")
    parser.add_argument("--height", type=int, default=480, help="image height in px")
    parser.add_argument("--json", type=Path, metavar="PATH", help="also write the results here")
    args = parser.parse_args(argv)
    frames = 50 if args.quick else args.frames
    if frames < 1 or args.width < 1 or args.height < 1:
        parser.error("--frames, --width and --height must be positive")
    report = run(frames, args.width, args.height)
    print(markdown(report))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=2) + "\n")
        print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
