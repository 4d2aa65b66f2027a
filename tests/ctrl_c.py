"""Ctrl-C in the command-line processes a test starts.

A shell starts a background job (``pytest ... &``, ``nohup``) with SIGINT ignored, and a
child process inherits that: Python then installs no KeyboardInterrupt handler, and a
test's SIGINT would be ignored by the command under test. Passed as ``preexec_fn``,
:func:`default_ctrl_c` gives the child SIGINT's default disposition, as in a terminal.
"""

from __future__ import annotations

import signal


def default_ctrl_c() -> None:
    """In the child, before it runs the command: SIGINT as a terminal delivers it."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
