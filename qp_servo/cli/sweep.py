"""``qp-servo sweep SPEC.toml --out DIR``: the command over :mod:`qp_servo.sweep`.

Wired into :mod:`qp_servo.cli.main` with :func:`add_parser` and :func:`main`. Like
every ``qp-servo`` command, a user error (bad spec, unknown controller or law option,
empty grid, unreachable cluster, rows already in DIR without ``--resume``) ends with
exit 2 and one line ``qp-servo: error: ...`` before any run starts.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ..exceptions import QpServoError
from ..runs.pool import EXIT_TERMINATED, Terminated, sigterm_as_interrupt
from ..sweep.engine import (
    MAX_WORKERS,
    STEPS_PER_S,
    check_record,
    check_workers,
    parse_cluster,
    run_sweep,
)
from ..sweep.report import summarise
from ..sweep.spec import MAX_CELLS, SweepSpec, load_spec
from ..sweep.store import read_rows
from .args import Parser, writable_dir
from .exit_codes import EXIT_INTERRUPTED, EXIT_USAGE

EPILOG = """\
Outputs: DIR/runs.parquet (one row per run, written as runs finish; DIR/runs/ holds
one file per run), DIR/summary.md, DIR/summary.json and PNG plots.
Clusters: --cluster local:N starts N local Dask worker processes; --cluster
tcp://HOST:PORT uses a running one, e.g. `dask scheduler --host HOST` then
`dask worker tcp://HOST:8786 --nworkers N --nthreads 1` on each machine (workers need
qp_servo installed). Dask deserialises what it is sent: use it on a trusted network
only, or with TLS set up in Dask's configuration.
"""


def _selector(text: str) -> dict[str, str]:
    """``--record KEY=VALUE[,KEY=VALUE...]``."""
    out = {}
    for part in [p for p in text.split(",") if p.strip()]:
        key, sep, value = part.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise argparse.ArgumentTypeError(
                f"--record needs COLUMN=VALUE[,COLUMN=VALUE...], got {text!r}"
            )
        out[key.strip()] = value.strip()
    if not out:
        raise argparse.ArgumentTypeError(f"--record needs COLUMN=VALUE, got {text!r}")
    return out


def _jobs(text: str) -> int:
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"--jobs must be a whole number >= 1, got {text!r}")
    return int(text)


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``sweep`` command to ``qp-servo``'s subparsers; return its parser."""
    p = subparsers.add_parser(
        "sweep",
        help="run a grid of closed-loop runs (controllers x scenarios x parameters x seeds)",
        description="Run every cell of a sweep spec (TOML), write one row per run to "
        "DIR/runs.parquet as runs finish, then DIR/summary.md, summary.json and plots.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("spec", metavar="SPEC.toml", help="the sweep spec")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument(
        "--cluster",
        metavar="ADDRESS",
        help="local:N (a Dask LocalCluster of N processes) or tcp://HOST:PORT (a Dask "
        "scheduler); default: local worker processes without Dask",
    )
    p.add_argument("--resume", action="store_true", help="skip the cells DIR has rows for")
    p.add_argument("--jobs", type=_jobs, help="local worker processes (default: CPU count)")
    p.add_argument(
        "--record",
        action="append",
        default=[],
        type=_selector,
        metavar="COLUMN=VALUE[,...]",
        help="also write a Rerun recording DIR/recordings/CELL_ID.rrd for the cells "
        "matching every pair (repeatable), e.g. controller=qp,seed=0",
    )
    p.add_argument(
        "--yes",
        action="store_true",
        help=f"run a spec of more than {MAX_CELLS} cells, or start more than {MAX_WORKERS} "
        "local workers",
    )
    p.add_argument("--no-plots", action="store_true", help="no PNG plots")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def estimate(spec: SweepSpec, workers: int | None) -> str:
    """One line before the sweep starts: its cells and a first estimate of their time,
    the control steps at :data:`~qp_servo.sweep.engine.STEPS_PER_S` rendered steps a
    second per worker (a remote cluster's workers are not known here: per worker). It
    says what it leaves out, the workers' start-up and each run's set-up; the progress
    line then estimates the time left from the finished runs' own times."""
    cells = spec.cells()
    steps = sum(c.scenario_obj.n_steps for c in cells)
    where = "local workers" if workers else "worker (a cluster's: divide by its workers)"
    workers = workers or 1
    seconds = steps / (STEPS_PER_S * workers)
    if seconds < 120:
        when = f"{seconds:.0f} s"
    elif seconds < 7200:
        when = f"{seconds / 60:.0f} min"
    else:
        when = f"{seconds / 3600:.1f} h"
    settings = len(cells) // max(1, len(spec.controllers) * len(spec.scenarios) * len(spec.seeds))
    return (
        f"sweep: {len(cells)} cells ({len(spec.controllers)} controllers x "
        f"{len(spec.scenarios)} scenarios x {settings} settings x {len(spec.seeds)} seeds), "
        f"{steps} control steps; first estimate {when} on {workers} {where} at "
        f"{STEPS_PER_S:g} steps/s each (start-up and each run's set-up not counted; the "
        "progress line re-estimates from the runs' times)"
    )


def build_parser() -> argparse.ArgumentParser:
    """A stand-alone ``qp-servo`` parser with only the ``sweep`` command."""
    parser = Parser(prog="qp-servo")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    add_parser(sub)
    return parser


def _run(args: argparse.Namespace) -> int:
    unlimited = 10**12  # --yes: any number of cells or workers.
    spec = load_spec(args.spec, max_cells=None if args.yes else MAX_CELLS)
    if args.cluster is not None:
        parse_cluster(args.cluster, unlimited if args.yes else None)
    if args.cluster is None:  # The local processes, the default (one per core) included.
        workers = check_workers(
            args.jobs or os.cpu_count() or 1, "--jobs", None if not args.yes else unlimited
        )
    else:
        kind, value = parse_cluster(args.cluster, unlimited)
        workers = int(value) if kind == "local" else None
    out = writable_dir(args.out, create=False)
    check_record(spec, args.record)
    if not args.quiet:
        print(estimate(spec, workers), file=sys.stderr)
    result = run_sweep(
        spec,
        out,
        cluster=args.cluster,
        resume=args.resume,
        progress=not args.quiet,
        jobs=args.jobs,
        record=args.record,
    )
    summarise(out, plots=not args.no_plots)
    print(
        f"sweep: {result.total} cells, {result.skipped} already done, {result.ran} run "
        f"({result.failed} failed) in {result.wall_s:.1f} s; wrote {out / 'runs.parquet'}, "
        f"{out / 'summary.md'}, {out / 'summary.json'}"
    )
    return 0


def main(args: argparse.Namespace | list[str] | None = None) -> int:
    """Run ``qp-servo sweep`` from parsed arguments (or an argument list); the exit code."""
    try:
        if not isinstance(args, argparse.Namespace):
            args = build_parser().parse_args(["sweep", *(args or [])])
        with sigterm_as_interrupt():  # Ctrl-C's clean-up on SIGTERM too.
            return _run(args)
    except QpServoError as exc:
        print(f"qp-servo: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt as exc:
        out = Path(getattr(args, "out", "DIR"))
        if out.is_dir() and read_rows(out):
            said = (
                f"every finished row is in {out / 'runs.parquet'} "
                "(rerun with --resume to complete the sweep)"
            )
        else:
            said = f"no run had finished: nothing was written to {out}"
        print(f"qp-servo: interrupted; {said}", file=sys.stderr)
        return EXIT_TERMINATED if isinstance(exc, Terminated) else EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
