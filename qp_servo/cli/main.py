"""The ``qp-servo`` command line: ``list``, ``demo``, ``run``, ``compare``, ``sweep``,
``calibrate``, ``live``.

Each command is a module of this package with ``add_parser(subparsers)`` and
``main(args) -> exit code``, over the public API. Every user error (unknown name,
malformed spec or file, bad number, unwritable path) ends with exit code 2 and one
line ``qp-servo: error: ...``, never a traceback; Ctrl-C ends with 130. Warnings raised
while a command runs (numpy's RuntimeWarnings, say) are printed when it ends; a command
refused or interrupted prints its one line alone (:func:`held_warnings`).
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from importlib.metadata import PackageNotFoundError, version

from ..exceptions import QpServoError
from . import calibrate, compare, demo, listing, live, run, sweep
from .args import Parser, UsageError
from .exit_codes import EXIT_INTERRUPTED, EXIT_USAGE, INTERRUPTED_LINE

#: The commands, in the order ``--help`` lists them.
COMMANDS = {
    "list": listing,
    "demo": demo,
    "run": run,
    "compare": compare,
    "sweep": sweep,
    "calibrate": calibrate,
    "live": live,
}


def _version() -> str:
    try:
        return version("qp_servo")
    except PackageNotFoundError:  # Run from a source tree that is not installed.
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    """The ``qp-servo`` parser, with every command."""
    parser = Parser(
        prog="qp-servo",
        description="Visual servoing in MuJoCo for any arm and camera: the paper's laws "
        "(Puma 560 Visual Servoing) and a QP controller (mink + qpsolvers).",
    )
    parser.add_argument("--version", action="version", version=f"qp-servo {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    for module in COMMANDS.values():
        module.add_parser(sub)
    return parser


@contextmanager
def held_warnings() -> Iterator[None]:
    """Hold the warnings raised in the block; show them when it ends, or drop them if
    it ends on a :class:`~qp_servo.exceptions.QpServoError` or a Ctrl-C (the error's
    line says what went wrong; an overflow warning of the value it refuses does not)."""
    catcher = warnings.catch_warnings(record=True)
    caught = catcher.__enter__()
    try:
        yield
    except (QpServoError, KeyboardInterrupt):
        caught.clear()
        raise
    finally:
        catcher.__exit__(None, None, None)
        for w in caught:  # After a bug's exception too: they may explain it.
            warnings.showwarning(w.message, w.category, w.filename, w.lineno, w.file, w.line)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``qp-servo``; returns the exit code."""
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv:
        parser.print_usage(sys.stderr)
        print(
            "qp-servo: error: a command is required (qp-servo --help lists them)", file=sys.stderr
        )
        return EXIT_USAGE
    try:
        with held_warnings():
            args = parser.parse_args(argv)
            if args.command is None:
                raise UsageError("a command is required (qp-servo --help lists them)")
            return COMMANDS[args.command].main(args)
    except QpServoError as exc:
        print(f"qp-servo: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(INTERRUPTED_LINE, file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
