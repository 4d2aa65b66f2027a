"""Calibration on the simulated arm, against the simulation's truth: the figures of
docs/calibration.md.

For each seed: ``qp-servo calibrate collect`` on the scene (default the FR3,
``fr3_sphere``: its 640x480 eye, fovy 60 deg) through the lens k1 -0.25, k2 0.08,
p1 0.001, p2 -0.0005 (``--views`` views), then ``calibrate intrinsics`` and
``calibrate hand-eye`` on that folder (the library functions they run), compared
with the truth (:mod:`qp_servo.acquisition.truth`): fx, fy (%), cx, cy (px), the RMS
reprojection error, the undistortion of the central 80 % (px), the mount (mm, deg).

Then, with the first seed's calibration, ``qp`` on the ``circle`` scenario three
times: on the ideal camera; on the distorted camera with the calibration
(``--intrinsics``, ``--camera-mount``); on the distorted camera without it. For
each: the steady centre error (px, the metric of ``qp-servo compare``) and the law's
measurement error over the run (the detected sphere centre against its exact image,
in normalised coordinates times f, px: what undistortion corrects).

Last, the cost per frame: an ideal and a distorted render, a sphere's detection and
its undistortion (median wall times on this machine).

Prints markdown tables; ``--json PATH`` also writes the rows and the summary.

Usage::

    python benchmarks/calibration_sim.py                  # seeds 0-5, 20 views, 20 s runs
    python benchmarks/calibration_sim.py --seeds 18 --no-loop
    python benchmarks/calibration_sim.py --quick          # 1 seed, 10 views, 2 s runs (~30 s)
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

try:
    import qp_servo  # noqa: F401
except ImportError:  # Run from a source checkout without installing the package.
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from qp_servo.acquisition import collect_views, intrinsics_errors, mount_error  # noqa: E402
from qp_servo.calibration import CalibrationBoard, save_mount  # noqa: E402
from qp_servo.calibration.folder import folder_hand_eye, folder_intrinsics  # noqa: E402
from qp_servo.camera import world_to_camera  # noqa: E402
from qp_servo.lens import Lens  # noqa: E402
from qp_servo.rendering.distorted import DistortedRenderer  # noqa: E402
from qp_servo.rendering.renderer import EyeRenderer  # noqa: E402
from qp_servo.runs.episode import ControllerSpec, SceneSpec, run_controller  # noqa: E402
from qp_servo.scenario import load_scenario  # noqa: E402
from qp_servo.scene import load_scene, reset_to_home  # noqa: E402
from qp_servo.targets.sphere import detect_sphere, sphere_image  # noqa: E402

DISTORTION = (-0.25, 0.08, 0.001, -0.0005, 0.0)


def calibrate_seed(scene_name: str, seed: int, views: int, folder: Path) -> dict:
    """Collect, calibrate and compare one seed; writes intrinsics.json and mount.json."""
    scene = load_scene(scene_name)
    start = time.perf_counter()
    acquisition = collect_views(scene, views, folder, DISTORTION, seed=seed)
    collect_s = time.perf_counter() - start
    board = CalibrationBoard()
    start = time.perf_counter()
    found = folder_intrinsics(folder, board).result
    intrinsics_s = time.perf_counter() - start
    K = found.K
    lens = Lens(*found.image_size, K[0, 0], K[1, 1], K[0, 2] + 0.5, K[1, 2] + 0.5,
                tuple(found.distortion))  # fmt: skip
    lens.save(folder / "intrinsics.json", found.rms_px)
    start = time.perf_counter()
    hand_eye = folder_hand_eye(folder, lens.K_opencv, np.array(lens.distortion), lens.size, board)
    hand_eye_s = time.perf_counter() - start
    mount = hand_eye.result.flange_T_camera
    save_mount(folder / "mount.json", acquisition.parent, mount)
    mount_mm, mount_deg = mount_error(mount, acquisition.parent_T_camera)
    return {
        "seed": seed,
        **intrinsics_errors(lens, acquisition.lens),
        "rms_px": found.rms_px,
        "corners": found.corner_count,
        "views_used": len(found.view_names),
        "mount_error_mm": mount_mm,
        "mount_error_deg": mount_deg,
        "hand_eye_method": hand_eye.result.method,
        "collect_s": collect_s,
        "intrinsics_s": intrinsics_s,
        "hand_eye_s": hand_eye_s,
    }


class MeasurementError:
    """A step observer: the law's detected sphere centre against the exact image of
    the sphere, compared in normalised coordinates and scaled by the true f (px)."""

    def __init__(self, loop) -> None:
        self.truth = loop.intrinsics
        self.law = loop.law_intrinsics
        self.radius = loop.target.radius
        self.errors: list[float] = []

    def __call__(self, record) -> None:
        detection = record.observation.detection
        if detection is None or not record.observation.new_frame or detection.truncated:
            return
        p_cam = world_to_camera(
            record.target_position, record.camera_rotation, record.camera_position
        )
        exact = sphere_image(p_cam, self.radius, self.truth).center
        seen = (np.asarray(detection.ellipse.center) - [self.law.cx, self.law.cy]) / self.law.f
        ideal = (exact - [self.truth.cx, self.truth.cy]) / self.truth.f
        self.errors.append(float(self.truth.f * np.linalg.norm(seen - ideal)))


def run_loop(scene_name: str, folder: Path, duration_s: float) -> dict:
    """``qp`` on the circle: ideal, distorted with the calibration, distorted without."""
    base = load_scenario("circle").with_overrides(duration_s=duration_s)
    cases = {
        "ideal camera": base,
        "distorted, calibrated": base.with_overrides(
            distortion=DISTORTION,
            intrinsics=str(folder / "intrinsics.json"),
            camera_mount=str(folder / "mount.json"),
        ),
        "distorted, not undistorted": base.with_overrides(distortion=DISTORTION),
    }
    out = {}
    for name, scenario in cases.items():
        observers: list[MeasurementError] = []

        def factory(loop, observers=observers):
            observers.append(MeasurementError(loop))
            return observers

        start = time.perf_counter()
        spec, scene = ControllerSpec("qp"), SceneSpec(scene_name)
        result = run_controller(spec, scenario, factory, scene=scene)
        errors = np.array(observers[0].errors)
        half = len(errors) // 2
        out[name] = {
            "center_error_px_steady": result.metrics["center_error_px_steady"],
            "center_error_px": result.metrics["center_error_px"],
            "measurement_error_px_mean": float(errors.mean()),
            "measurement_error_px_max": float(errors.max()),
            "measurement_error_px_steady": float(errors[half:].mean()),
            "wall_s": time.perf_counter() - start,
        }
    return out


def timings(scene_name: str, frames: int) -> dict:
    """Median wall times (ms): an ideal and a distorted render of the scene's eye at
    its start pose, a sphere's detection, and its undistortion."""
    model = load_scene(scene_name).model
    data = mujoco.MjData(model)
    reset_to_home(model, data)
    out = {}
    with EyeRenderer(model) as ideal, DistortedRenderer(model, DISTORTION) as distorted:
        for name, renderer in (("render_ideal_ms", ideal), ("render_distorted_ms", distorted)):
            buffer = np.empty(renderer.shape, dtype=np.uint8)
            times = []
            for _ in range(frames):
                start = time.perf_counter()
                renderer.render(data, out=buffer)
                times.append(time.perf_counter() - start)
            out[name] = 1000 * float(np.median(times))
        image = distorted.render(data)
        lens = distorted.lens
    detection = detect_sphere(image)
    for name, work in (
        ("detect_sphere_ms", lambda: detect_sphere(image)),
        ("undistort_sphere_ms", lambda: detection.undistorted(lens)),
    ):
        times = []
        for _ in range(frames):
            start = time.perf_counter()
            work()
            times.append(time.perf_counter() - start)
        out[name] = 1000 * float(np.median(times))
    out["sphere_pixels"] = detection.area_px
    return out


COLUMNS = (
    ("seed", "seed", "{:d}"),
    ("fx %", "fx_error_pct", "{:+.3f}"),
    ("fy %", "fy_error_pct", "{:+.3f}"),
    ("cx px", "cx_error_px", "{:+.2f}"),
    ("cy px", "cy_error_px", "{:+.2f}"),
    ("RMS px", "rms_px", "{:.3f}"),
    ("undist. px", "undistortion_error_px", "{:.3f}"),
    ("mount mm", "mount_error_mm", "{:.3f}"),
    ("mount deg", "mount_error_deg", "{:.4f}"),
    ("collect s", "collect_s", "{:.1f}"),
)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scene", default="fr3_sphere", help="an arm scene (default fr3_sphere)")
    parser.add_argument("--seeds", type=int, default=6, help="seeds 0..N-1 (default 6)")
    parser.add_argument("--views", type=int, default=20, help="views per seed (default 20)")
    parser.add_argument("--duration", type=float, help="loop runs, s (default 20; --quick 2)")
    parser.add_argument("--no-loop", action="store_true", help="calibration figures only")
    parser.add_argument("--quick", action="store_true", help="1 seed, 10 views, 2 s runs")
    parser.add_argument("--json", type=Path, help="also write the rows and summary here")
    args = parser.parse_args(argv)
    seeds, views = (1, 10) if args.quick else (args.seeds, args.views)
    duration = args.duration if args.duration is not None else (2.0 if args.quick else 20.0)
    print(f"{args.scene}, {views} views, distortion {list(DISTORTION)}\n")
    print("| " + " | ".join(name for name, _, _ in COLUMNS) + " |")
    print("|" + "---:|" * len(COLUMNS))
    rows, loop = [], None
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(seeds):
            folder = Path(tmp) / f"seed{seed}"
            rows.append(calibrate_seed(args.scene, seed, views, folder))
            cells = [f.format(rows[-1][k]) for _, k, f in COLUMNS]
            print("| " + " | ".join(cells) + " |", flush=True)
        keys = [k for _, k, _ in COLUMNS if k != "seed"]
        median = {k: float(np.median([r[k] for r in rows])) for k in keys}
        worst = {k: float(np.max([abs(r[k]) for r in rows])) for k in keys}
        for label, values in (("median", median), ("worst (absolute)", worst)):
            cells = [label] + [f.format(values[k]) for _, k, f in COLUMNS[1:]]
            print("| " + " | ".join(cells) + " |")
        if not args.no_loop:
            loop = run_loop(args.scene, Path(tmp) / "seed0", duration)
    if loop is not None:
        print(f"\nqp, circle, {duration:g} s, with seed 0's calibration:\n")
        print("| camera | steady centre error px | law's measurement error px: steady, mean, max |")
        print("|---|---:|---:|")
        for name, m in loop.items():
            print(
                f"| {name} | {m['center_error_px_steady']:.4f} | "
                f"{m['measurement_error_px_steady']:.4f}, {m['measurement_error_px_mean']:.4f}, "
                f"{m['measurement_error_px_max']:.3f} |"
            )
    times = timings(args.scene, 10 if args.quick else 100)
    print(
        f"\nper frame (median, this machine): ideal render {times['render_ideal_ms']:.2f} ms, "
        f"distorted render {times['render_distorted_ms']:.2f} ms; sphere detection "
        f"{times['detect_sphere_ms']:.2f} ms, its undistortion "
        f"{times['undistort_sphere_ms']:.2f} ms ({times['sphere_pixels']} pixels)"
    )
    if args.json:
        payload = {"scene": args.scene, "views": views, "rows": rows, "median": median,
                   "worst": worst, "loop": loop, "timings": times}  # fmt: skip
        args.json.write_text(json.dumps(payload, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
