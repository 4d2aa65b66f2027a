"""The ``qp-servo`` console script's entry point (and ``python -m qp_servo``'s).

The commands import mujoco, OpenCV, Rerun and SciPy: seconds of start-up. A Ctrl-C in
those seconds would end in a KeyboardInterrupt traceback, before :func:`.main.main`
has its own handler; :func:`main` imports the commands inside that handling, so an
interrupt ends as it does later: one line, exit code :data:`~.exit_codes.EXIT_INTERRUPTED`. This
module imports the standard library alone (and ``qp_servo``'s package is lazy), for
the same reason. Output into a pipe whose reader has gone ends quietly too.
"""

from __future__ import annotations

import importlib
import os
import sys

from .exit_codes import EXIT_BROKEN_PIPE, EXIT_INTERRUPTED, INTERRUPTED_LINE


def main(argv: list[str] | None = None) -> int:
    """Run the command line (:func:`qp_servo.cli.main.main`); returns the exit code."""
    try:
        commands = importlib.import_module("qp_servo.cli.main")  # Start-up: module doc.
    except KeyboardInterrupt:
        print(INTERRUPTED_LINE, file=sys.stderr)
        return EXIT_INTERRUPTED
    try:
        return commands.main(argv)
    except BrokenPipeError:
        # The reader of stdout has gone (``qp-servo list | head``): no traceback, and
        # stdout to /dev/null so that Python's flush at exit does not fail again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
