"""Sweeps: grids of closed-loop runs, run locally or on a Dask cluster, with statistics.

Library first; ``qp-servo sweep`` (:mod:`qp_servo.cli.sweep`) only calls these::

    from qp_servo.sweep import load_spec, run_sweep, summarise

    spec = load_spec("benchmarks/specs/robustness.toml")   # validated, InvalidSweep if not
    run_sweep(spec, "out/robustness", cluster=None, resume=False)  # or "local:4", "tcp://..."
    summary = summarise("out/robustness")          # summary.md, summary.json, plots
    rows = read_rows("out/robustness")             # one dict per finished run

Modules: :mod:`.spec` (the TOML form and its validation), :mod:`.engine` (local
processes or Dask), :mod:`.store` (one Parquet file per finished run, compacted into
``runs.parquet``), :mod:`.stats` (definitions: bootstrap intervals, success, Wilson,
paired differences), :mod:`.report` and :mod:`.plots`.
"""

import importlib

#: Public name -> its module. Loaded on first use, so that ``qp_servo.cli`` can import
#: :mod:`qp_servo.cli.sweep` without importing MuJoCo, SciPy or pyarrow.
_EXPORTS = {
    "ClusterError": "engine",
    "SweepResult": "engine",
    "SweepStatus": "engine",
    "connect": "engine",
    "run_cell": "engine",
    "run_sweep": "engine",
    "summarise": "report",
    "summarise_rows": "report",
    "Cell": "spec",
    "InvalidSweep": "spec",
    "SweepSpec": "spec",
    "load_spec": "spec",
    "parse_spec": "spec",
    "bootstrap_ci": "stats",
    "is_success": "stats",
    "paired_differences": "stats",
    "success_rate": "stats",
    "wilson_interval": "stats",
    "TIMING_KEYS": "store",
    "compact": "store",
    "comparable": "store",
    "read_rows": "store",
}


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(list(globals()) + list(_EXPORTS))


__all__ = [
    "TIMING_KEYS",
    "Cell",
    "ClusterError",
    "InvalidSweep",
    "SweepResult",
    "SweepSpec",
    "SweepStatus",
    "bootstrap_ci",
    "compact",
    "comparable",
    "connect",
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
