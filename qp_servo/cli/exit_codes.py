"""The command line's exit codes and its interrupted line (standard library only: the
console script's entry, :mod:`.entry`, reads them before it imports the commands)."""

#: The exit code of a usage error (bad input).
EXIT_USAGE = 2
#: The exit code of a command ended by Ctrl-C: 128 + SIGINT, as a shell reports it.
EXIT_INTERRUPTED = 130
#: The exit code when stdout's reader has gone (a pipe into ``head``), as Python's own.
EXIT_BROKEN_PIPE = 1
#: What an interrupted command prints (to stderr).
INTERRUPTED_LINE = "qp-servo: interrupted"
