r"""The joint acceleration that tracking a moving marker takes: what a jitter measure
cannot go below on ``marker_circle``.

``jitter_rad_s2`` (``qp_servo/metrics.py``) is the RMS of the commanded joint
acceleration :math:`\|\Delta \dot q_{cmd}\| / T`: at a still goal it measures only
chatter, but on a moving target it also holds the motion the tracking needs. This
script runs a law (default ``qp-marker``) on a scenario in exact vision, takes the
camera's pose at its last step as the goal pose relative to the marker, and moves that
pose with the marker along its trajectory for one more period (the marker translates
and does not turn: the goal camera translates with it). The joints of that ideal
tracker come from mink's IK at every control period (warm-started at the last
solution; a free camera's "joints" are its pose), and their RMS acceleration
:math:`\|\Delta^2 q\| / T^2` is printed beside the law's own steady jitter (second
half of its run) and its final pose error.

Usage::

    python benchmarks/tracking_acceleration.py                         # the Puma
    python benchmarks/tracking_acceleration.py --robot free-camera
    python benchmarks/tracking_acceleration.py --controller qp-points --scenario marker_circle
    python benchmarks/tracking_acceleration.py --quick --json out.json    # 2 s of ideal tracking
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from qp_servo.robots.inverse_kinematics import reach
from qp_servo.runs.episode import ControllerSpec, SceneSpec, run_controller
from qp_servo.scenario import load_scenario


def ideal_tracking(controller: str, scenario: str, robot: str, period_s: float) -> dict:
    """The law's steady jitter and the ideal tracker's RMS joint acceleration (module
    docstring) over ``period_s`` seconds after the run's end."""
    sc = load_scenario(scenario).with_overrides(vision="exact")
    records, loops = [], []

    def observers(loop):
        loops.append(loop)
        return [records.append]

    result = run_controller(
        ControllerSpec(controller), sc, observers_factory=observers, scene=SceneSpec(robot=robot)
    )
    loop, last = loops[0], records[-1]
    kinematics = loop.law.kinematics
    period = loop.period
    times = last.time_s + np.arange(0.0, period_s + 3 * period, period)
    q = np.asarray(last.q, dtype=float)
    joints = []
    for t in times:
        shift = loop.trajectory.position(t) - loop.trajectory.position(last.time_s)
        q = reach(
            kinematics, last.camera_rotation, last.camera_position + shift, q,
            restarts=0, iterations=50,
        )  # fmt: skip
        if q is None:
            raise SystemExit(f"the IK found no joints for the goal pose at t = {t:.2f} s")
        joints.append(q)
    accel = np.diff(np.array(joints), 2, axis=0) / period**2
    m = result.metrics
    return {
        "jitter_rad_s2_steady": m["jitter_rad_s2_steady"],
        "final_translation_error_mm": m["final_translation_error_mm"],
        "final_rotation_error_deg": m["final_rotation_error_deg"],
        "ideal_rms_accel_rad_s2": float(np.sqrt(np.mean(np.sum(accel**2, axis=1)))),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--controller", default="qp-marker", help="preset (default qp-marker)")
    parser.add_argument("--scenario", default="marker_circle", help="default marker_circle")
    parser.add_argument("--robot", choices=("arm", "free-camera"), default="arm")
    parser.add_argument(
        "--period", type=float, default=None, help="ideal tracking span, s (default 8)"
    )
    parser.add_argument("--quick", action="store_true", help="2 s of ideal tracking")
    parser.add_argument("--json", metavar="PATH", help="write the figures as JSON")
    args = parser.parse_args(argv)
    span = args.period or (2.0 if args.quick else 8.0)
    r = ideal_tracking(args.controller, args.scenario, args.robot, span)
    if args.json:
        Path(args.json).write_text(json.dumps(r, indent=2) + "\n", encoding="utf-8")
    print(
        f"{args.controller} on {args.scenario} ({args.robot}, exact vision): steady jitter "
        f"{r['jitter_rad_s2_steady']:.3f} rad/s^2, final pose error "
        f"{r['final_translation_error_mm']:.2f} mm / {r['final_rotation_error_deg']:.3f} deg; "
        f"the ideal tracker's RMS joint acceleration {r['ideal_rms_accel_rad_s2']:.3f} rad/s^2"
    )


if __name__ == "__main__":
    main()
