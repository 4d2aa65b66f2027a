"""The marker cases side by side: the textbook four-point case and the classic
failures of IBVS and PBVS (Chaumette 1998), on the free camera and the Puma.

Each case (``marker_textbook``, ``marker_rotation_180``, ``marker_tilt``,
``marker_circle``, ``marker_visibility``) runs point IBVS (``ibvs-points``), PBVS on
the marker's position (``pbvs``) and the textbook PBVS on the camera's
(``pbvs-camera``), 2.5-D (``2.5d``), IBVS on the sides' lines (``ibvs-lines``), the QP
on the corners (``qp-points``) with and without its visibility limit, the QP for
markers (``qp-marker``) and the same on the lines (``--descriptor lines``), the same on each
frame's pose (``--law-option estimator=image``), and ``qp-marker`` on
the textbook PBVS features (``--descriptor pose-camera``, a 40 px margin) with and
without its visibility limit, on ``--robot free-camera`` (scene
``free_camera_marker``) and the Puma (``marker_tracking``), dynamic and rendered. Per
run: converged (the corner error stays <= 2 px to the end), time to converge, the
steady corner error and jitter (second half of the run), the camera's final pose error
from its goal (ground truth), lost steps, joint-limit and velocity-bound steps, the
smallest margin of the detected corners to the image border, the camera's path length
and its largest retreat along the optical axis. One Markdown table per case goes to
stdout (the tables of docs/markers.md).

Usage::

    python benchmarks/marker_cases.py [--json out.json] [--cases marker_textbook,...] [--jobs N]
        [--controllers qp-marker,...] [--vision rendered|exact]

The runs go to ``--jobs`` spawned worker processes (default: the CPU count).
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from qp_servo.runs.episode import ControllerSpec, SceneSpec, run_controller
from qp_servo.runs.pool import EpisodePool, worker_count
from qp_servo.scenario import VISIONS, load_scenario

CASES = (
    "marker_textbook",
    "marker_rotation_180",
    "marker_tilt",
    "marker_circle",
    "marker_visibility",
)
#: The image margin of qp-marker on the textbook PBVS features, px: the detector lost
#: the marker seen at 56 deg with its corners 22 px from the border (marker_visibility),
#: so the default 20 px is too little there.
PBVS_MARGIN_PX = 40.0
#: (label, preset, descriptor, law options)
CONTROLLERS = (
    ("ibvs-points", "ibvs-points", None, ()),
    ("pbvs", "pbvs", None, ()),
    ("pbvs-camera", "pbvs-camera", None, ()),
    ("2.5d", "2.5d", None, ()),
    ("ibvs-lines", "ibvs-lines", None, ()),
    ("qp-points", "qp-points", None, ()),
    ("qp-points, no visibility limit", "qp-points", None, (("visibility_margin_px", None),)),
    ("qp-marker", "qp-marker", None, ()),
    ("qp-marker on lines", "qp-marker", "lines", ()),
    # The same law servoing on each frame's pose (its image filter): the buzz the world
    # frame's pose filter removes (docs/qp.md, stillness at the goal).
    ("qp-marker on each frame's pose", "qp-marker", None, (("estimator", "image"),)),
    (
        "qp-marker on pose-camera",
        "qp-marker",
        "pose-camera",
        (("visibility_margin_px", PBVS_MARGIN_PX),),
    ),
    (
        "qp-marker on pose-camera, no visibility limit",
        "qp-marker",
        "pose-camera",
        (("visibility_margin_px", None),),
    ),
)
ROBOTS = ("free-camera", "arm")


def run(job: tuple[str, str, str, str, tuple, str]) -> dict:
    case, robot, label, preset, descriptor, options, vision = job
    spec = ControllerSpec(preset, descriptor, options=options)
    scenario = load_scenario(case).with_overrides(vision=vision)
    try:
        m = run_controller(spec, scenario, scene=SceneSpec(None, robot)).metrics
    except Exception as exc:  # A case a law cannot even start is a finding too.
        return {"case": case, "robot": robot, "controller": label, "error": str(exc)}
    return m | {"case": case, "robot": robot, "controller": label, "error": ""}


def table(rows: list[dict], case: str) -> str:
    head = (
        "| robot | controller | converged | time to converge s | corner error px (steady) | "
        "steady jitter rad/s^2 | final pose error mm / deg | "
        "lost steps | joint-limit steps | velocity-bound steps | corners' least margin px | "
        "camera path m | retreat m |"
    )
    lines = [head, "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        if r["case"] != case:
            continue
        if r["error"]:
            lines.append(f"| {r['robot']} | {r['controller']} | error: {r['error']} ||||||||||")
            continue
        settle = r["settling_time_s"]
        steady = r["center_error_px_steady"]
        margin = r["image_margin_px_min"]
        mm, deg = r.get("final_translation_error_mm"), r.get("final_rotation_error_deg")
        pose = "-" if mm is None or deg is None else f"{mm:.1f} / {deg:.2f}"
        lines.append(
            f"| {r['robot']} | {r['controller']} | {'yes' if settle is not None else 'no'} | "
            f"{'-' if settle is None else f'{settle:.2f}'} | "
            f"{'-' if steady is None else f'{steady:.2f}'} | "
            f"{r['jitter_rad_s2_steady']:.3f} | {pose} | {r['target_lost_steps']} | "
            f"{r['joint_limit_violations']} | {r['velocity_limit_violations']} | "
            f"{'-' if margin is None else f'{margin:.1f}'} | "
            f"{r['camera_path_m']:.3f} | {r['retreat_m']:.3f} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", help="also write every run's metrics here")
    parser.add_argument("--cases", default=",".join(CASES), help="comma-separated cases")
    parser.add_argument("--jobs", type=int, help="worker processes (default: the CPU count)")
    parser.add_argument(
        "--controllers", help="comma-separated labels to run (default: all of CONTROLLERS)"
    )
    parser.add_argument(
        "--vision", choices=VISIONS, default="rendered", help="rendered (default) or exact"
    )
    args = parser.parse_args(argv)
    cases = [c for c in args.cases.split(",") if c]
    wanted = None if args.controllers is None else set(args.controllers.split(","))
    jobs = [
        (case, robot, label, preset, descriptor, options, args.vision)
        for case in cases
        for robot in ROBOTS
        for label, preset, descriptor, options in CONTROLLERS
        if wanted is None or label in wanted
    ]
    cores = os.cpu_count() or 1
    workers = worker_count(len(jobs), cores, args.jobs or cores)
    found: dict[int, dict] = {}
    with EpisodePool(workers) as pool:
        for index, row in pool.imap_unordered(run, [(job,) for job in jobs]):
            found[index] = row
            print(f"{row['case']} {row['robot']} {row['controller']} done", file=sys.stderr)
    rows = [found[i] for i in range(len(jobs))]
    for case in cases:
        print(f"{case}:\n\n{table(rows, case)}\n")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
