"""The QP's weight sweep behind the `qp` preset (README, "Choosing the QP's weights").

For each (smoothness, damping, depth weight) it runs `qp` on the reference circle
without and with 0.5 px pixel noise, and on a 0.5 m sideways jump of a static target
(`--scenario static --trajectory jump:offset=0.5,axis=-y,period=3 --duration 5.9`),
and reports steady centre and depth error, jitter, and on the jump the joints' total
travel (a law drifting through its null space travels far for nothing). Every row is
one `qp-servo run --controller qp --law-option ...` per condition.

    python benchmarks/qp_weights.py [--quick] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

from qp_servo.compare import ControllerSpec, run_controller
from qp_servo.scenario import load_scenario

#: (smoothness, damping, depth weight): the first is the law's old default, the last
#: the `qp` preset.
CONFIGS = (
    (20.0, 1.0, 1.0),
    (300.0, 1.0, 1.0),
    (300.0, 1.0, 4.0),
    (100.0, 30.0, 4.0),
    (200.0, 60.0, 4.0),
)
JUMP = "jump:offset=0.5,axis=-y,period=3"


def _scenario(condition: str, duration: float | None):
    if condition == "jump":
        sc = load_scenario("static").with_overrides(trajectory=JUMP, duration_s=5.9)
    else:
        sc = load_scenario("circle").with_overrides(
            pixel_noise_px=0.5 if condition == "noise" else 0.0
        )
    return sc.with_overrides(duration_s=duration) if duration else sc


def _run(args):
    (smooth, damping, depth), condition, duration = args
    options = (("smoothness", smooth), ("damping", damping), ("depth_weight", depth))
    metrics = run_controller(ControllerSpec("qp", options=options), _scenario(condition, duration))
    return (smooth, damping, depth), condition, metrics.metrics


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="first and last rows, 3 s runs")
    parser.add_argument("--duration", type=float, help="override every run's duration (s)")
    parser.add_argument("--json", help="write the results to this JSON file")
    args = parser.parse_args(argv)
    configs = (CONFIGS[0], CONFIGS[-1]) if args.quick else CONFIGS
    duration = args.duration or (3.0 if args.quick else None)
    jobs = [(c, cond, duration) for c in configs for cond in ("clean", "noise", "jump")]
    results: dict = {}
    with ProcessPoolExecutor(max_workers=2, mp_context=get_context("spawn")) as pool:
        for i, (config, condition, metrics) in enumerate(pool.map(_run, jobs), 1):
            results.setdefault(config, {})[condition] = metrics
            print(f"[{i}/{len(jobs)}] {config} {condition}", file=sys.stderr)
    print(
        "| √ρ (smooth) | √μ (damping) | depth weight | centre px | depth cm | jitter | "
        "jitter, 0.5 px noise | joint travel on the jump, rad |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for (smooth, damping, depth), r in results.items():
        c, n, j = r["clean"], r["noise"], r["jump"]
        print(
            f"| {smooth:g} | {damping:g} | ×{depth:g} | {c['center_error_px_steady']:.2f} | "
            f"{100 * c['depth_error_m_steady']:.2f} | {c['jitter_rad_s2']:.2f} | "
            f"{n['jitter_rad_s2']:.2f} | {j['joint_travel_rad']:.1f} |"
        )
    if args.json:
        rows = [
            {"smoothness": s, "damping": d, "depth_weight": w, **r}
            for (s, d, w), r in results.items()
        ]
        with open(args.json, "w") as f:
            json.dump({"rows": rows}, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
