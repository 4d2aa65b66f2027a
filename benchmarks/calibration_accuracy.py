"""How accurately, and how fast, the calibration recovers a synthetic camera and mount.

For each seed, on the synthetic bench of :mod:`qp_servo.calibration.synthetic` (no
MuJoCo): a 640x480 camera, fx 620, fy 615, cx 322.3, cy 238.7 px (OpenCV's pixel
centres), distortion k1 -0.25, k2 0.08, p1 0.001, p2 -0.0005, k3 0; the default
12 x 9 ChArUco board; a 0.8 px lens blur and 1 grey level of sensor noise.

- intrinsics: ``--views`` views from ``calibration_poses``, rendered, detected and
  calibrated; the errors of fx, fy (%), cx, cy (px), the RMS reprojection error, and
  the largest distance, over a 33 x 25 grid of the central 80 % of the image, between
  undistorting with the estimated and the true model (px);
- hand-eye: ``--poses`` board views from ``hand_eye_poses`` with a known mount, board
  poses from the detections (true intrinsics), ``calibrate_hand_eye``; the mount's
  error (mm, deg);
- times: rendering + detection per view, ``calibrate_intrinsics`` for all views,
  ``calibrate_hand_eye`` (wall clock, this machine).

Prints one markdown row per seed and the median and worst over seeds; ``--json PATH``
also writes them.

Usage::

    python benchmarks/calibration_accuracy.py              # seeds 0-11, 20 views
    python benchmarks/calibration_accuracy.py --quick      # seeds 0-1
    python benchmarks/calibration_accuracy.py --seeds 30 --views 25 --json out.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

try:
    import qp_servo.calibration as qc
except ImportError:  # Run from a source checkout without installing the package.
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    import qp_servo.calibration as qc

from qp_servo.calibration.transforms import difference, invert, pose  # noqa: E402

SIZE = (640, 480)
K = np.array([[620.0, 0.0, 322.3], [0.0, 615.0, 238.7], [0.0, 0.0, 1.0]])
DIST = np.array([-0.25, 0.08, 0.001, -0.0005, 0.0])
FLANGE_T_CAMERA = pose(np.array([0.1, -0.2, 1.4]), [0.03, -0.05, 0.08])
BASE_T_BOARD = pose(np.array([np.pi, 0.0, 0.3]), [0.6, 0.1, 0.0])
BLUR_PX, NOISE = 0.8, 1.0


def grid_error_px(K_est: np.ndarray, dist_est: np.ndarray) -> float:
    width, height = SIZE
    u, v = np.meshgrid(
        np.linspace(0.1 * width, 0.9 * width, 33), np.linspace(0.1 * height, 0.9 * height, 25)
    )
    grid = np.stack([u.ravel(), v.ravel()], axis=1)
    gap = qc.undistort_points(grid, K_est, dist_est) - qc.undistort_points(grid, K, DIST)
    return float(np.linalg.norm(gap, axis=1).max())


def run_seed(renderer: qc.BoardRenderer, seed: int, views: int, poses: int) -> dict:
    rng = np.random.default_rng(seed)
    start = time.perf_counter()
    detections = [
        qc.detect_board(renderer.render(p, NOISE, rng), renderer.board)
        for p in qc.calibration_poses(renderer, views, rng)
    ]
    per_view = (time.perf_counter() - start) / views
    start = time.perf_counter()
    result = qc.calibrate_intrinsics(detections)
    calibrate_s = time.perf_counter() - start

    flanges, boards = [], []
    for camera_T_board in qc.hand_eye_poses(renderer, poses, rng):
        flanges.append(BASE_T_BOARD @ invert(camera_T_board) @ invert(FLANGE_T_CAMERA))
        detection = qc.detect_board(renderer.render(camera_T_board, NOISE, rng), renderer.board)
        boards.append(qc.estimate_board_pose(detection, K, DIST).camera_T_board)
    start = time.perf_counter()
    mount = qc.calibrate_hand_eye(flanges, boards)
    hand_eye_s = time.perf_counter() - start
    mount_mm, mount_deg = difference(FLANGE_T_CAMERA, mount.flange_T_camera)
    return {
        "seed": seed,
        "fx_error_pct": 100 * abs(result.K[0, 0] / K[0, 0] - 1),
        "fy_error_pct": 100 * abs(result.K[1, 1] / K[1, 1] - 1),
        "cx_error_px": abs(result.K[0, 2] - K[0, 2]),
        "cy_error_px": abs(result.K[1, 2] - K[1, 2]),
        "rms_px": result.rms_px,
        "grid_error_px": grid_error_px(result.K, result.distortion),
        "corners": result.corner_count,
        "rejected_corners": sum(len(c) for c in result.rejected_corners.values()),
        "mount_error_mm": mount_mm,
        "mount_error_deg": mount_deg,
        "render_detect_ms_per_view": 1000 * per_view,
        "calibrate_intrinsics_s": calibrate_s,
        "calibrate_hand_eye_s": hand_eye_s,
    }


COLUMNS = (
    ("seed", "seed", "{:d}"),
    ("fx %", "fx_error_pct", "{:.3f}"),
    ("fy %", "fy_error_pct", "{:.3f}"),
    ("cx px", "cx_error_px", "{:.2f}"),
    ("cy px", "cy_error_px", "{:.2f}"),
    ("RMS px", "rms_px", "{:.3f}"),
    ("grid px", "grid_error_px", "{:.3f}"),
    ("mount mm", "mount_error_mm", "{:.3f}"),
    ("mount deg", "mount_error_deg", "{:.4f}"),
    ("view ms", "render_detect_ms_per_view", "{:.0f}"),
    ("intrinsics s", "calibrate_intrinsics_s", "{:.3f}"),
    ("hand-eye s", "calibrate_hand_eye_s", "{:.3f}"),
)


def row(values: dict, label: str | None = None) -> str:
    cells = [
        label if (label and key == "seed") else fmt.format(values[key]) for _, key, fmt in COLUMNS
    ]
    return "| " + " | ".join(cells) + " |"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=12, help="seeds 0..N-1 (default 12)")
    parser.add_argument("--views", type=int, default=20, help="intrinsic views per seed")
    parser.add_argument("--poses", type=int, default=12, help="hand-eye poses per seed")
    parser.add_argument("--quick", action="store_true", help="2 seeds")
    parser.add_argument("--json", type=Path, help="also write the rows and summary here")
    args = parser.parse_args(argv)
    seeds = 2 if args.quick else args.seeds
    start = time.perf_counter()
    renderer = qc.BoardRenderer(qc.CalibrationBoard(), K, DIST, SIZE, blur_px=BLUR_PX)
    setup_s = time.perf_counter() - start
    print(f"renderer set-up (texture, distortion maps): {setup_s:.3f} s\n")
    print("| " + " | ".join(name for name, _, _ in COLUMNS) + " |")
    print("|" + "---:|" * len(COLUMNS))
    rows = []
    for seed in range(seeds):
        rows.append(run_seed(renderer, seed, args.views, args.poses))
        print(row(rows[-1]), flush=True)
    keys = [key for _, key, _ in COLUMNS if key != "seed"]
    median = {k: float(np.median([r[k] for r in rows])) for k in keys}
    worst = {k: float(np.max([r[k] for r in rows])) for k in keys}
    print(row({"seed": 0, **median}, "median"))
    print(row({"seed": 0, **worst}, "worst"))
    if args.json:
        summary = {"setup_s": setup_s, "median": median, "worst": worst}
        args.json.write_text(json.dumps({"rows": rows, "summary": summary}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
