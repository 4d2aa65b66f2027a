"""Sweeps: grids of closed-loop runs, run locally or on a Dask cluster, with statistics.

Library first; ``qp-servo sweep`` (:mod:`qp_servo.cli.sweep`) only calls these::

    from qp_servo.sweep import load_spec, run_sweep, summarise

    spec = load_spec("benchmarks/specs/robustness.toml")   # validated, InvalidSweep if not
    run_sweep(spec, "out/robustness", cluster=None, resume=False)  # or "local:4", "tcp://..."
    summary = summarise("out/robustness")          # summary.md, summary.json, plots
    rows = read_rows("out/robustness")             # one dict per finished run

Modules: :mod:`.spec` (the TOML form and its validation), :mod:`.engine` (local
processes or Dask), :mod:`.store` (one Parquet file per finished run, compacted into
``runs.parquet``), :mod:`.folder` (the output folder, one sweep at a time),
:mod:`.stats` (definitions: bootstrap intervals, success, Wilson, paired differences),
:mod:`.report` and :mod:`.plots`.
"""

from .engine import ClusterError, SweepResult, SweepStatus, connect, run_cell, run_sweep
from .folder import FolderError, FolderInUse, hold_folder
from .report import summarise, summarise_rows
from .spec import Cell, InvalidSweep, SweepSpec, load_spec, parse_spec
from .stats import bootstrap_ci, is_success, paired_differences, success_rate, wilson_interval
from .store import TIMING_KEYS, compact, comparable, read_rows

__all__ = [
    "TIMING_KEYS",
    "Cell",
    "ClusterError",
    "FolderError",
    "FolderInUse",
    "InvalidSweep",
    "SweepResult",
    "SweepSpec",
    "SweepStatus",
    "bootstrap_ci",
    "compact",
    "comparable",
    "connect",
    "hold_folder",
    "is_success",
    "load_spec",
    "paired_differences",
    "parse_spec",
    "read_rows",
    "run_cell",
    "run_sweep",
    "success_rate",
    "summarise",
    "summarise_rows",
    "wilson_interval",
]
