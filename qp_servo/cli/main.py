"""The ``qp-servo`` command line: ``list``, ``demo``, ``run`` and ``compare``.

Every user error (unknown name, malformed spec or file, bad number, unwritable path)
ends with exit code 2 and one line ``qp-servo: error: ...``, never a traceback.
"""

from __future__ import annotations

import argparse
import sys

from ..exceptions import QpServoError
from .args import (
    EXIT_USAGE,
    _add_controller_flags,
    _add_format,
    _add_image_every,
    _add_recording_flags,
    _add_scenario_flags,
    _add_scene_flags,
    _integer,
    _Parser,
)
from .compare import _cmd_compare
from .demo import _cmd_demo
from .listing import _cmd_list
from .run import _cmd_run


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="qp-servo",
        description="Image-based visual servoing of a simulated Puma 560 with an "
        "eye-in-hand camera: the paper's laws and a QP controller.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    sub.add_parser(
        "list",
        help="scenes, scenarios, controllers, descriptors, trajectories, QP solvers",
        description="List what is available.",
    )

    demo = sub.add_parser(
        "demo",
        help="render the eye camera once, detect the sphere, print its features",
        description="Render, detect, print features.",
    )
    demo.add_argument("--descriptor", default=None, help="only this descriptor")
    demo.add_argument("--save", help="also save the image as PNG here")
    demo.add_argument("--scene", help="built-in scene name or MJCF path (sphere_tracking)")

    run = sub.add_parser(
        "run",
        help="run one controller on a scenario",
        description="Run one controller on a scenario and print its metrics.",
    )
    run.add_argument("--controller", required=True, help="preset name, see `qp-servo list`")
    _add_controller_flags(run)
    _add_scene_flags(run)
    _add_scenario_flags(run)
    _add_recording_flags(run)
    run.add_argument("--metrics-json", help="write the run's metrics to this JSON file")
    _add_format(run)
    run.add_argument("--quiet", action="store_true", help="no progress bar")

    cmp_ = sub.add_parser(
        "compare",
        help="run several controllers on the same scenario side by side",
        description="Run controllers on one scenario (in parallel processes), print a "
        "table, write DIR/metrics.json, DIR/comparison.png and DIR/comparison.rrd.",
    )
    cmp_.add_argument(
        "--controllers",
        help="comma-separated presets (default: paper-a,paper-b,paper-c,qp,qp-triangle)",
    )
    cmp_.add_argument("--out", required=True, help="output directory")
    cmp_.add_argument("--no-rrd", action="store_true", help="do not write comparison.rrd")
    _add_format(cmp_)
    cmp_.add_argument(
        "--jobs",
        type=_integer("--jobs", 1),
        help="cores to use (default: all); the runs go to as many worker processes as "
        "balance them (5 runs on 2 cores: 3)",
    )
    _add_image_every(cmp_)
    cmp_.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_controller_flags(cmp_)
    _add_scene_flags(cmp_)
    _add_scenario_flags(cmp_)

    from . import sweep as sweep_command

    sweep_command.add_parser(sub)
    return parser


def _cmd_sweep(args) -> int:
    from . import sweep as sweep_command

    return sweep_command.main(args)


COMMANDS = {
    "list": _cmd_list,
    "demo": _cmd_demo,
    "run": _cmd_run,
    "compare": _cmd_compare,
    "sweep": _cmd_sweep,
}


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``qp-servo``; returns the exit code."""
    try:
        args = build_parser().parse_args(argv)
        return COMMANDS[args.command](args)
    except QpServoError as exc:
        print(f"qp-servo: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("qp-servo: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
