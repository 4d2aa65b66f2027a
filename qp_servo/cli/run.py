"""``qp-servo run``: one controller on one scenario, its metrics printed (and saved)."""

from __future__ import annotations

import argparse
import sys

from ..json_files import write_json
from ..outputs.progress import Progress
from ..outputs.table import print_table
from ..recording import close_stream
from ..runs.episode import recorder_factory, run_controller
from .args import (
    add_calibration_flags,
    add_controller_flags,
    add_format,
    add_recording_flags,
    add_scenario_flags,
    add_scene_flags,
    controller_specs,
    open_sink,
    scenario_from_args,
    scene_spec,
    writable_file,
)


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``run`` to ``qp-servo``'s subparsers."""
    p = subparsers.add_parser(
        "run",
        help="run one controller on a scenario",
        description="Run one controller on a scenario and print its metrics.",
    )
    p.add_argument("--controller", required=True, help="preset name, see `qp-servo list`")
    add_controller_flags(p)
    add_scene_flags(p)
    add_scenario_flags(p)
    add_calibration_flags(p)
    add_recording_flags(p)
    p.add_argument("--metrics-json", help="write the run's metrics to this JSON file")
    add_format(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def main(args: argparse.Namespace) -> int:
    """Run the command; its exit code."""
    scenario = scenario_from_args(args)
    (spec,) = controller_specs([args.controller], args, scenario)
    metrics_path = writable_file(args.metrics_json, "--metrics-json") if args.metrics_json else None
    stream = open_sink(args)
    bar = Progress(1, "steps", enabled=not args.quiet)
    scene = scene_spec(args)
    if stream is None:
        result = run_controller(spec, scenario, progress=bar, scene=scene)
    else:
        try:
            observers = recorder_factory(stream, spec.name, "", args.image_every)
            result = run_controller(
                spec, scenario, observers, progress=bar, keep_images=True, scene=scene
            )
        finally:
            close_stream(stream)
    bar.close()
    print_table([result.metrics], args.format)  # stdout holds the table alone: it parses.
    if args.rrd:
        print(f"recording written to {args.rrd} (open it with: rerun {args.rrd})", file=sys.stderr)
    if metrics_path is not None:
        write_json(metrics_path, result.metrics)
        print(f"metrics written to {metrics_path}", file=sys.stderr)
    return 0
