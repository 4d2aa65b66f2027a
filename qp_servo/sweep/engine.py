"""Running a sweep's cells: local worker processes, or a Dask distributed cluster.

:func:`run_sweep` runs every cell of a :class:`~qp_servo.sweep.spec.SweepSpec` not yet
finished in ``out_dir`` and writes one row per run as it finishes
(:mod:`qp_servo.sweep.store`). A run that raises is a row with its ``error``; the
sweep goes on.

Engines (``cluster``):

- ``None``: ``jobs`` spawned processes (default: the CPU count), no server: the
  :class:`~qp_servo.runs.pool.EpisodePool` of every local run. A worker that dies
  (segfault, OOM kill) breaks the pool: a new one is started and the unfinished cells
  are submitted again (each at most :data:`MAX_ATTEMPTS` times).
- ``"local:N"``: a Dask ``LocalCluster`` of N worker processes, one thread each.
- ``"tcp://HOST:PORT"`` (or any Dask scheduler address): a running Dask cluster. The
  scheduler reschedules the tasks of a worker that dies on the other workers
  (Dask's ``distributed.scheduler.allowed-failures``, default 3, then the cell's row
  has a ``KilledWorker`` error). Workers need qp_servo installed (same version) and
  render headless (``MUJOCO_GL=egl``, the package's default); start them with
  ``--nthreads 1`` so that each process renders one run at a time. Dask unpickles
  what it is sent: use a trusted network only, or TLS set up in Dask's configuration.

Each run renders in its worker process with its own renderer (one per run).
"""

from __future__ import annotations

import contextlib
import logging
import os
import socket
import sys
import time
import traceback
import uuid
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..json_files import write_json
from ..outputs.progress import Progress
from ..runs.episode import SceneSpec, run_recorded
from ..runs.pool import MAX_ATTEMPTS, EpisodePool
from .folder import hold_folder
from .spec import Cell, InvalidSweep, SweepSpec
from .store import RowStore

#: Most local worker processes a sweep starts unless asked (``--yes``): each renders
#: with its own OpenGL context and holds a few hundred MB.
MAX_WORKERS = 64
#: Rendered control steps a worker runs per second, for the sweep's first time estimate
#: before any run (``benchmarks/loop_rate.py`` measures about 240 on 2 cores with a
#: recording); it leaves out the workers' start-up and each run's set-up, which the
#: estimate during the sweep (:func:`remaining_s`) counts.
STEPS_PER_S = 200.0
#: Default seconds to wait for a cluster's scheduler, then for its first worker.
CONNECT_TIMEOUT_S = 10.0
WORKER_TIMEOUT_S = 60.0


class ClusterError(InvalidSweep):
    """The cluster cannot be used: Dask missing, address unreachable, no workers."""


@dataclass(frozen=True)
class SweepStatus:
    """Where a sweep stands, passed to a ``progress`` callable after each finished cell.

    ``eta_s`` is an estimate of the seconds left, made again after each cell
    (:func:`remaining_s`); None until a run has a measured time.
    """

    total: int
    skipped: int
    done: int
    failed: int
    left: int
    elapsed_s: float
    eta_s: float | None
    last: dict[str, Any] | None = None


@dataclass(frozen=True)
class SweepResult:
    """What :func:`run_sweep` did: cells in the sweep, skipped as finished, run, failed."""

    out_dir: Path
    total: int
    skipped: int
    ran: int
    failed: int
    wall_s: float


# --------------------------------------------------------------------------- worker side


def run_cell(task: Mapping[str, Any]) -> dict[str, Any]:
    """Run one cell (in a worker process) and return its row; never raises for a
    failing run: the row then has an ``error`` and no metrics. A cell with a
    ``record`` path writes its recording there (entities at the root)."""
    start = time.perf_counter()
    row: dict[str, Any] = dict(task["labels"])
    metrics: dict[str, Any] = {}
    error = ""
    try:
        spec, scenario = task["controller_spec"], task["scenario"]
        scene = SceneSpec(robot=task.get("robot", "arm"))
        metrics = run_recorded(spec, scenario, task.get("record"), scene=scene, prefix="").metrics
    except Exception as exc:  # A failing run is a row, not the end of the sweep.
        error = _one_line(exc)
        if os.environ.get("QP_SERVO_SWEEP_TRACEBACK"):
            traceback.print_exc()
    for key, value in metrics.items():
        row.setdefault(key, value)
    row.update(
        wall_s=time.perf_counter() - start,
        host=socket.gethostname(),
        pid=os.getpid(),
        error=error,
        cell_id=task["cell_id"],
        cell_index=task["cell_index"],
    )
    return row


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _error_row(task: Mapping[str, Any], error: str) -> dict[str, Any]:
    return dict(task["labels"]) | {
        "wall_s": None,
        "host": None,
        "pid": None,
        "error": error,
        "cell_id": task["cell_id"],
        "cell_index": task["cell_index"],
    }


# --------------------------------------------------------------------------- engines


def _local_workers(tasks: int, jobs: int | None) -> int:
    """The local worker processes of ``tasks`` cells: ``jobs`` (default: the CPU count),
    at most one per cell."""
    return max(1, min(tasks, jobs or os.cpu_count() or 1))


def remaining_s(wall_s: Sequence[float], left: int, workers: int) -> float | None:
    """The seconds a sweep has left, estimated from its finished runs: their mean wall
    time (``wall_s``, each run's set-up included, the workers' start-up not) times the
    ``left`` cells, over ``workers`` processes running at once; None without a time.

    The time elapsed since the sweep started is no measure: it holds the workers'
    start-up, which an estimate from it would count again for every cell left.
    """
    if not wall_s:
        return None
    return sum(wall_s) / len(wall_s) * left / max(1, workers)


def _local(tasks: list[dict], jobs: int | None) -> Iterator[dict[str, Any]]:
    """Rows of ``tasks`` as they finish, from spawned worker processes; a cell whose
    worker died :data:`MAX_ATTEMPTS` times is a row with that error."""
    jobs = _local_workers(len(tasks), jobs)
    died = f"worker process died ({MAX_ATTEMPTS} attempts)"
    with EpisodePool(jobs, attempts=MAX_ATTEMPTS) as pool:
        rows = pool.imap_unordered(
            run_cell, [(t,) for t in tasks], died=lambda i: _error_row(tasks[i], died)
        )
        for _, row in rows:
            yield row


def _import_distributed():
    try:
        import distributed  # Lazy: Dask is the optional extra qp_servo[cluster].
    except ImportError:
        raise ClusterError(
            "--cluster needs Dask: pip install 'qp_servo[cluster]' (dask and distributed)"
        ) from None
    return distributed


def check_workers(count: int, flag: str, max_workers: int | None = None) -> int:
    """``count`` worker processes on this machine, unless more than ``max_workers``
    (default :data:`MAX_WORKERS`; None here means that default, use a large number to
    allow more).

    Raises:
        ClusterError: Too many (each is a process with its own renderer).
    """
    limit = MAX_WORKERS if max_workers is None else max_workers
    if count > limit:
        raise ClusterError(
            f"{flag} asks for {count} worker processes on this machine, more than "
            f"{limit}: pass --yes to start them all"
        )
    return count


def parse_cluster(cluster: str, max_workers: int | None = None) -> tuple[str, int | str]:
    """``("local", N)`` for ``local:N``, ``("address", ADDRESS)`` otherwise.

    Raises:
        ClusterError: A malformed value, or ``local:N`` with N above ``max_workers``
            (:func:`check_workers`).
    """
    text = cluster.strip()
    if text.startswith("local:") or text == "local":
        count = text.partition(":")[2]
        if not count.isdigit() or int(count) < 1:
            raise ClusterError(f"--cluster local:N needs a worker count N >= 1 (got {cluster!r})")
        return "local", check_workers(int(count), "--cluster", max_workers)
    scheme, sep, rest = text.partition("://")
    if not sep or not rest or scheme not in ("tcp", "tls", "inproc", "ucx", "ws", "wss"):
        raise ClusterError(
            f"--cluster must be local:N or a scheduler address such as tcp://HOST:PORT "
            f"(got {cluster!r})"
        )
    return "address", text


@contextlib.contextmanager
def connect(
    cluster: str,
    connect_timeout_s: float = CONNECT_TIMEOUT_S,
    worker_timeout_s: float = WORKER_TIMEOUT_S,
):
    """A ``distributed.Client`` for ``cluster`` (``local:N`` starts a LocalCluster of N
    worker processes with one thread each), closed on exit.

    Args:
        cluster: ``local:N`` or a scheduler address (:func:`parse_cluster`).
        connect_timeout_s: Seconds to wait for the scheduler at an address.
        worker_timeout_s: Seconds to wait for the cluster's first worker.

    Raises:
        ClusterError: Dask missing, address unreachable or no worker within
            ``worker_timeout_s``.
    """
    kind, value = parse_cluster(cluster)
    distributed = _import_distributed()
    local = None
    try:
        if kind == "local":
            local = distributed.LocalCluster(
                n_workers=int(value),
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
            client = distributed.Client(local)
        else:
            client = distributed.Client(value, timeout=connect_timeout_s)
    except ClusterError:
        raise
    except Exception as exc:
        if local is not None:
            local.close()
        raise ClusterError(f"cannot reach the cluster at {cluster}: {_one_line(exc)}") from None
    try:
        try:
            client.wait_for_workers(1, timeout=worker_timeout_s)
        except Exception:
            raise ClusterError(
                f"the cluster at {cluster} has no worker (waited {worker_timeout_s:g} s)"
            ) from None
        yield client
    finally:
        with contextlib.suppress(Exception):
            client.close()
        if local is not None:
            with contextlib.suppress(Exception):
                local.close()


def _dask(tasks: list[dict], client) -> Iterator[dict[str, Any]]:
    """Rows of ``tasks`` as they finish on a Dask cluster."""
    from distributed import as_completed  # Lazy: Dask is the optional extra.

    session = uuid.uuid4().hex[:8]
    futures = {}
    for task in tasks:
        future = client.submit(
            run_cell, task, key=f"qp-servo-cell-{task['cell_id']}-{session}", pure=False
        )
        futures[future] = task
    try:
        for future in as_completed(futures):
            task = futures[future]
            try:
                yield future.result()
            except Exception as exc:  # KilledWorker (after retries) or a lost task.
                yield _error_row(task, _one_line(exc))
    finally:
        with contextlib.suppress(Exception):
            client.cancel(list(futures))


# --------------------------------------------------------------------------- the sweep


def _same(value: Any, wanted: Any) -> bool:
    """A cell's value equals a selector's (given as text on the command line: "1" and
    "1.0" both select 1.0)."""
    if value == wanted or str(value) == str(wanted):
        return True
    try:
        return float(value) == float(wanted)
    except (TypeError, ValueError):
        return False


def _matches(cell: Cell, selectors: Sequence[Mapping[str, Any]]) -> bool:
    labels = cell.labels()
    return any(all(_same(labels.get(k), v) for k, v in sel.items()) for sel in selectors)


def _task(cell: Cell, out_dir: Path, record: bool) -> dict[str, Any]:
    return {
        "cell_id": cell.cell_id,
        "cell_index": cell.index,
        "labels": cell.labels(),
        "controller_spec": cell.controller_spec,
        "scenario": cell.scenario_obj,
        "robot": cell.robot,
        "record": str(out_dir / "recordings" / f"{cell.cell_id}.rrd") if record else None,
    }


def check_record(spec: SweepSpec, record: Sequence[Mapping[str, Any]]) -> None:
    """Each ``--record`` selector names known columns and matches at least one cell."""
    columns = {"controller", "scenario", "seed", *spec.grid_keys}
    for selector in record:
        bad = [k for k in selector if k not in columns]
        if bad:
            raise InvalidSweep(
                f"--record: unknown column {bad[0]!r} (valid: {', '.join(sorted(columns))})"
            )
        if not any(_matches(c, [selector]) for c in spec.cells()):
            raise InvalidSweep(f"--record {selector} matches no cell of the sweep")


def _progress_bar(total: int) -> Callable[[SweepStatus], None]:
    """The sweep's progress line (off a terminal, at most one every few seconds:
    :class:`~qp_servo.outputs.progress.Progress`)."""
    bar = Progress(total, "cells")

    def show(status: SweepStatus) -> None:
        eta = "?" if status.eta_s is None else _duration(status.eta_s)
        runs = f"{status.done} run" + ("s" if status.done != 1 else "")
        bar.advance(f"{status.failed} failed, {status.left} left, est. {eta} more (from {runs})")
        if status.left == 0:
            bar.close()

    return show


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    if seconds < 60:
        return f"{seconds} s"
    if seconds < 3600:
        return f"{seconds // 60} min {seconds % 60:02d} s"
    return f"{seconds // 3600} h {seconds % 3600 // 60:02d} min"


def run_sweep(
    spec: SweepSpec,
    out_dir: str | Path,
    cluster: str | None = None,
    resume: bool = False,
    progress: bool | Callable[[SweepStatus], None] = True,
    jobs: int | None = None,
    record: Sequence[Mapping[str, Any]] = (),
    client=None,
    connect_timeout_s: float = CONNECT_TIMEOUT_S,
    worker_timeout_s: float = WORKER_TIMEOUT_S,
) -> SweepResult:
    """Run the sweep's cells and write their rows to ``out_dir`` (see the module doc).

    Args:
        spec: From :func:`~qp_servo.sweep.spec.load_spec` or ``parse_spec``.
        out_dir: Output folder (``runs/``, ``runs.parquet``, ``spec.json``).
        cluster: ``None`` (local processes), ``"local:N"`` or a scheduler address.
        resume: Skip the cells that have a row without error (failed ones run again).
            Without it the folder must hold no rows yet.
        progress: A progress bar on stderr (True), nothing (False), or a callable that
            gets a :class:`SweepStatus` after each finished cell.
        jobs: Local worker processes (default: the CPU count).
        record: Selectors (column -> value): matching cells also write a Rerun
            recording ``DIR/recordings/CELL_ID.rrd`` (on the worker's file system).
        client: An existing ``distributed.Client`` to use instead of ``cluster``.
        connect_timeout_s: Seconds to wait for ``cluster``'s scheduler (:func:`connect`).
        worker_timeout_s: Seconds to wait for ``cluster``'s first worker.

    Raises:
        InvalidSweep: Rows already in ``out_dir`` without ``resume``, rows there that are
            not cells of ``spec``, a bad ``record``.
        FolderError: ``out_dir`` cannot be created or written;
            :class:`~qp_servo.sweep.folder.FolderInUse` if another sweep holds it
            (:func:`~qp_servo.sweep.folder.hold_folder`).
        ClusterError: The cluster cannot be used; raised before any run starts.
    """
    out = Path(out_dir)
    check_record(spec, record)
    cells = spec.cells()
    failed = ran = 0
    with contextlib.ExitStack() as stack:
        # Made and locked (one sweep at a time), removed again if nothing is written.
        stack.enter_context(hold_folder(out))
        store = RowStore(out)  # Reads the rows already there; creates nothing.
        if store.rows and not resume:
            raise InvalidSweep(
                f"{out} already holds {len(store.rows)} rows of a sweep: "
                "pass --resume to complete it, or choose another --out"
            )
        foreign = set(store.rows) - {c.cell_id for c in cells}
        if foreign:
            # A changed spec, or scenario definitions that changed since the rows were
            # written: mixing them would count stale runs in the summary.
            raise InvalidSweep(
                f"{out} holds {len(foreign)} rows that are not cells of this spec (the spec "
                "or the scenarios changed since they ran): choose another --out"
            )
        finished = store.finished()
        todo = [c for c in cells if c.cell_id not in finished]
        tasks = [_task(c, out, bool(record) and _matches(c, record)) for c in todo]
        callback = _progress_bar(len(tasks)) if progress is True else (progress or None)
        remote = client if client is not None else cluster
        if not tasks:
            rows: Iterable[dict] = ()
        elif client is not None:
            rows = _dask(tasks, client)
        elif cluster is not None:
            connected = connect(cluster, connect_timeout_s, worker_timeout_s)
            rows = _dask(tasks, stack.enter_context(connected))
        else:
            rows = _local(tasks, jobs)
        # The first run can start (the cluster answered): only now is anything written.
        write_json(out / "spec.json", spec.to_dict(), default=str)
        start = time.perf_counter()
        walls: list[float] = []
        seen: set[tuple] = set()  # The (host, pid) of the workers that gave rows.
        try:
            for row in rows:
                store.add(row)
                ran += 1
                failed += bool(row.get("error"))
                if row.get("wall_s") is not None:
                    walls.append(float(row["wall_s"]))
                    seen.add((row.get("host"), row.get("pid")))
                if callback is not None:
                    elapsed = time.perf_counter() - start
                    left = len(tasks) - ran
                    # Local: the pool's size; a cluster's: the workers seen so far.
                    workers = _local_workers(len(tasks), jobs) if remote is None else len(seen)
                    callback(
                        SweepStatus(
                            total=len(cells),
                            skipped=len(cells) - len(tasks),
                            done=ran,
                            failed=failed,
                            left=left,
                            elapsed_s=elapsed,
                            eta_s=remaining_s(walls, left, workers),
                            last=row,
                        )
                    )
        finally:
            close = getattr(rows, "close", None)
            if close is not None:
                close()  # Stops the workers (local) or cancels the tasks (Dask).
            store.compact()
    if progress is True and not tasks:
        print("sweep: every cell already has a row", file=sys.stderr)
    return SweepResult(
        out, len(cells), len(cells) - len(tasks), ran, failed, time.perf_counter() - start
    )
