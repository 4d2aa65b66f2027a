"""The rows of a sweep on disk, kept safe from crashes.

Each finished run is written at once as its own small Parquet file,
``DIR/runs/CELL_ID.parquet`` (written to a temporary name, then renamed: a file there
is always complete, even after SIGKILL). ``DIR/runs.parquet`` holds every row in one
table, rewritten (again by rename) every few seconds during a sweep and at its end or
interruption; :func:`read_rows` reads the per-run files, so it sees every finished
row even if the sweep was killed before its last compaction.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

RUNS_DIR = "runs"
RUNS_FILE = "runs.parquet"
#: Columns that depend on the machine and load, not on the run's definition.
TIMING_KEYS = frozenset(
    {"wall_s", "wall_time_s", "step_time_us_median", "step_time_us_p99", "host", "pid"}
)


def _table(rows: Sequence[dict[str, Any]]):
    """A pyarrow table of rows with possibly different keys (union, first-seen order);
    a column whose values do not share a type is stored as JSON text."""
    columns: dict[str, None] = {}
    for row in rows:
        for key in row:
            columns.setdefault(key, None)
    arrays = {}
    for key in columns:
        values = [row.get(key) for row in rows]
        try:
            arrays[key] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError, TypeError, OverflowError):
            arrays[key] = pa.array(
                [None if v is None else json.dumps(v, default=str) for v in values], pa.string()
            )
    return pa.table(arrays) if arrays else pa.table({})


def _write_atomic(table, path: Path) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def write_row(out_dir: Path, row: dict[str, Any]) -> Path:
    """Write one finished run's row as ``DIR/runs/CELL_ID.parquet`` (atomically)."""
    folder = Path(out_dir) / RUNS_DIR
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{row['cell_id']}.parquet"
    _write_atomic(_table([row]), path)
    return path


def read_rows(out_dir: str | Path) -> list[dict[str, Any]]:
    """Every finished row of a sweep folder: the per-run files of ``DIR/runs/`` (the
    source of truth), or ``DIR/runs.parquet`` alone if the folder has no ``runs/``.
    Rows are in file-name order; :func:`compact` sorts them by the sweep's order."""
    out = Path(out_dir)
    folder = out / RUNS_DIR
    if folder.is_dir():
        rows = []
        for path in sorted(folder.glob("*.parquet")):
            rows.extend(pq.read_table(path).to_pylist())
        return rows
    if (out / RUNS_FILE).is_file():
        return pq.read_table(out / RUNS_FILE).to_pylist()
    return []


def compact(out_dir: str | Path, rows: Iterable[dict[str, Any]] | None = None) -> Path:
    """(Re)write ``DIR/runs.parquet`` from ``rows`` (default: :func:`read_rows`), sorted
    by the sweep's order (the ``cell_index`` column), atomically."""
    out = Path(out_dir)
    rows = list(read_rows(out) if rows is None else rows)
    rows.sort(key=lambda r: (r.get("cell_index") is None, r.get("cell_index") or 0))
    path = out / RUNS_FILE
    _write_atomic(_table(rows), path)
    return path


class RowStore:
    """Rows of one sweep folder: writes each at once, compacts every ``every_s``."""

    def __init__(self, out_dir: Path, every_s: float = 5.0) -> None:
        self.out_dir = Path(out_dir)
        self.every_s = every_s
        self.rows: dict[str, dict[str, Any]] = {r["cell_id"]: r for r in read_rows(out_dir)}
        self._last = time.monotonic()

    def finished(self, retry_failed: bool = True) -> set[str]:
        """Cell ids with a row (without the failed ones if ``retry_failed``)."""
        return {k for k, r in self.rows.items() if not (retry_failed and r.get("error"))}

    def add(self, row: dict[str, Any]) -> None:
        write_row(self.out_dir, row)
        self.rows[row["cell_id"]] = row
        if time.monotonic() - self._last >= self.every_s:
            self.compact()

    def compact(self) -> Path:
        self._last = time.monotonic()
        return compact(self.out_dir, self.rows.values())


def comparable(row: dict[str, Any]) -> dict[str, Any]:
    """A row without its timing and host columns, NaN as None: rows of the same cell
    compare equal whichever machine ran them."""

    def clean(v):
        return None if isinstance(v, float) and math.isnan(v) else v

    return {k: clean(v) for k, v in row.items() if k not in TIMING_KEYS}
