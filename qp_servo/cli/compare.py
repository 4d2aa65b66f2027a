"""``qp-servo compare``: several controllers on one scenario, side by side."""

from __future__ import annotations

import argparse
import sys

from ..outputs.table import print_table
from ..runs.compare import DEFAULT_CONTROLLERS, OUTPUTS, compare
from ..runs.pool import EXIT_TERMINATED, Terminated, sigterm_as_interrupt
from .args import (
    add_calibration_flags,
    add_controller_flags,
    add_format,
    add_image_every,
    add_scenario_flags,
    add_scene_flags,
    controller_specs,
    integer,
    names,
    scenario_from_args,
    scene_spec,
    writable_dir,
)


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``compare`` to ``qp-servo``'s subparsers."""
    p = subparsers.add_parser(
        "compare",
        help="run several controllers on the same scenario side by side",
        description="Run controllers on one scenario (in parallel processes), print a "
        "table, write DIR/metrics.json, DIR/comparison.png and DIR/comparison.rrd.",
    )
    p.add_argument(
        "--controllers",
        help=f"comma-separated presets (default: {','.join(DEFAULT_CONTROLLERS)})",
    )
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--no-rrd", action="store_true", help="do not write comparison.rrd")
    add_format(p)
    p.add_argument(
        "--jobs",
        type=integer("--jobs", 1),
        help="cores to use (default: all); the runs go to as many worker processes as "
        "balance them (5 runs on 2 cores: 3)",
    )
    add_image_every(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_controller_flags(p)
    add_scene_flags(p)
    add_scenario_flags(p)
    add_calibration_flags(p)
    return p


def main(args: argparse.Namespace) -> int:
    """Run the command; its exit code."""
    scenario = scenario_from_args(args)
    presets = (
        list(DEFAULT_CONTROLLERS)
        if args.controllers is None
        else names("--controllers", args.controllers)
    )
    specs = controller_specs(presets, args, scenario)
    out = writable_dir(args.out)
    try:
        with sigterm_as_interrupt():  # Ctrl-C's clean-up on SIGTERM too (workers, parts).
            runs = compare(
                specs,
                scenario,
                out,
                record=not args.no_rrd,
                jobs=args.jobs,
                image_every=args.image_every,
                show_progress=not args.quiet,
                scene=scene_spec(args),
            )
    except Terminated:
        print("qp-servo: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    print_table([r.metrics for r in runs], args.format)  # stdout holds the table alone.
    written = [n for n in OUTPUTS if not (args.no_rrd and n.endswith(".rrd"))]
    print("wrote " + ", ".join(str(out / w) for w in written), file=sys.stderr)
    return 0
