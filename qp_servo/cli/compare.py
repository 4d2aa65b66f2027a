"""TODO."""

from __future__ import annotations

import sys

from ..runs.pool import EXIT_TERMINATED, Terminated, sigterm_as_interrupt
from .args import UsageError, _scenario, _scene_spec, _specs, _writable_dir


def _cmd_compare(args) -> int:
    from ..runs.compare import DEFAULT_CONTROLLERS, OUTPUTS, compare, print_table

    scenario = _scenario(args)
    names = (
        DEFAULT_CONTROLLERS
        if not args.controllers
        else [n.strip() for n in args.controllers.split(",") if n.strip()]
    )
    if not names:
        raise UsageError("--controllers names no controller")
    if len(set(names)) != len(names):
        raise UsageError("--controllers names a controller twice")
    specs = _specs(list(names), args, scenario)
    out = _writable_dir(args.out)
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
                scene=_scene_spec(args),
            )
    except Terminated:
        print("qp-servo: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    print_table([r.metrics for r in runs], args.format)
    written = [n for n in OUTPUTS if not (args.no_rrd and n.endswith(".rrd"))]
    print("wrote " + ", ".join(str(out / w) for w in written))
    return 0
