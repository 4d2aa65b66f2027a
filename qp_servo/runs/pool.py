r"""The one process pool of qp_servo: episodes in spawned worker processes.

:func:`~qp_servo.runs.compare.compare`, a sweep's local engine and the benchmarks
run their episodes through :class:`EpisodePool`:

- the workers are spawned, never forked: each renders with its own OpenGL context;
- results come as they finish (:meth:`EpisodePool.imap_unordered`), with at most
  ``window`` tasks submitted and unfinished, so that an interrupt has little queued
  work to cancel;
- a worker that dies (segfault, OOM kill) breaks the pool: a new one is started and
  the unfinished tasks are submitted again, each at most ``attempts`` times;
- on the way out the workers are ended: waited for after a normal end, terminated
  and joined after an exception (Ctrl-C's :class:`KeyboardInterrupt` included), so
  that none outlives the pool.

Each worker runs its BLAS (OpenBLAS under numpy and scipy) on one thread
(``threadpoolctl``): an episode's matrices are small, and with the default of one
thread per core, two workers on 2 cores ran a ``qp-marker`` marker episode in 29.5 s
each instead of 16 s (the threads spin and take each other's cores; same metrics to the
last bit).

Workers leave signals to the parent: SIGTERM ends them (its default action, whatever
they inherited) and SIGINT is ignored (Ctrl-C signals the whole process group; the
parent then terminates them). The pool installs no signal handler in the parent:
:func:`sigterm_as_interrupt` is for the command line, where SIGTERM should take
Ctrl-C's clean path.

Workers end with their parent however it dies, SIGKILL included (nothing of the parent
then runs to terminate them): on Linux the kernel kills a worker when the parent's
thread that started it ends (``prctl(PR_SET_PDEATHSIG)``; use a pool from one thread,
the one that closes it), elsewhere a thread of the worker polls its parent's pid.

How many workers: :func:`worker_count` (the runs of one comparison are about equally
long, :func:`balanced_workers` spreads them over the cores).

A task can say how far it is (a run's steps, for the parent's progress bar): a pool
made with ``counters`` shares that many integers with its workers (a shared array,
handed to each worker when it starts), a task writes one with :func:`report_count`,
and :meth:`EpisodePool.imap_unordered` hands them to its ``tick`` while it waits.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from multiprocessing import get_context
from typing import Any

from threadpoolctl import threadpool_limits

#: Attempts per task when its worker process dies.
MAX_ATTEMPTS = 3
#: Seconds to wait for a terminated worker before killing it.
JOIN_TIMEOUT_S = 5.0
#: Seconds between a worker's checks that its parent lives, where the kernel cannot
#: end it with its parent (not Linux).
PARENT_POLL_S = 0.5
#: ``prctl``'s option: the signal the kernel sends this process when its parent ends.
_PR_SET_PDEATHSIG = 1
#: The exit code of a command ended by SIGTERM: 128 + 15, as a shell reports it.
EXIT_TERMINATED = 128 + signal.SIGTERM


class WorkerDied(BrokenProcessPool):
    """A task's worker process died on each of its attempts."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread within :func:`sigterm_as_interrupt`.

    A :class:`KeyboardInterrupt`, so that it takes every clean-up path that Ctrl-C
    takes; a command tells the two apart to exit with :data:`EXIT_TERMINATED`.
    """


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Within the block, SIGTERM raises :class:`Terminated` in the main thread.

    Ctrl-C's path then serves both: the pools terminate and join their workers,
    :func:`~qp_servo.runs.compare.compare` removes its part files, a sweep keeps its
    finished rows. Once raised, further SIGTERMs are ignored until the block ends,
    so that they do not cut the clean-up short (it is bounded: each worker is
    killed after :data:`JOIN_TIMEOUT_S`). The previous handler is restored on exit.

    For a command's entry point, in the main thread: a library must not take over
    its caller's signals, so nothing in qp_servo installs this by itself.
    """

    def raise_terminated(signum, frame) -> None:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        raise Terminated()

    previous = signal.signal(signal.SIGTERM, raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _end_with_parent(parent_pid: int) -> None:
    """End this process when its parent (pid ``parent_pid``) ends, however it ends:
    SIGKILL from the kernel on Linux, else a daemon thread that polls the parent's pid
    every :data:`PARENT_POLL_S`; at once if the parent has already gone."""
    watched = False
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            libc = ctypes.CDLL(None, use_errno=True)
            pdeathsig = ctypes.c_ulong(int(signal.SIGKILL))
            watched = libc.prctl(_PR_SET_PDEATHSIG, pdeathsig, 0, 0, 0) == 0
    if not watched:

        def poll() -> None:
            while os.getppid() == parent_pid:
                time.sleep(PARENT_POLL_S)
            os._exit(1)

        threading.Thread(target=poll, name="end-with-parent", daemon=True).start()
    if os.getppid() != parent_pid:  # The parent died before the watch was set.
        os._exit(1)


def _submitted(executor: ProcessPoolExecutor, fn: Callable, /, *args, **kwargs) -> Future:
    """``executor.submit(fn, ...)`` with SIGINT blocked in this thread meanwhile: a worker
    the submit starts inherits the blocked signal, so a Ctrl-C while it imports (seconds)
    is not a KeyboardInterrupt traceback of its own; :func:`_start_worker` then ignores
    SIGINT and unblocks it. Here a Ctrl-C that came meanwhile arrives when the submit
    returns (blocked, not lost)."""
    if not hasattr(signal, "pthread_sigmask"):  # Not POSIX: no masks to inherit.
        return executor.submit(fn, *args, **kwargs)
    before = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        return executor.submit(fn, *args, **kwargs)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, before)


#: In a worker process: the counters its pool shares with the parent (set once, by
#: :func:`_start_worker`), or None.
_worker_counts: Any = None


def _start_worker(parent_pid: int, counts: Any = None) -> None:
    """Each worker's initializer: it ends with its parent (pid ``parent_pid``), SIGTERM
    ends it, SIGINT is the parent's business (blocked from the worker's start, ignored
    from here), its BLAS runs on one thread (module doc),
    and it keeps its pool's counters."""
    global _worker_counts
    _end_with_parent(parent_pid)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if hasattr(signal, "pthread_sigmask"):  # Blocked since its start (_submitted).
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    threadpool_limits(limits=1, user_api="blas")
    _worker_counts = counts


def report_count(slot: int, count: int) -> None:
    """In a task of a pool with counters: set counter ``slot`` to ``count`` (the parent
    reads it in :meth:`EpisodePool.imap_unordered`'s ``tick``); elsewhere nothing."""
    if _worker_counts is not None:
        _worker_counts[slot] = int(count)


class EpisodePool:
    """Spawned worker processes that run picklable functions (see the module doc).

    Use it as a context manager: on leaving the block the workers are waited for, or
    terminated and joined if the block raised.

    Args:
        workers: Worker processes (see :func:`worker_count`).
        attempts: Times a task is submitted when its worker process dies.
        window: Tasks submitted and unfinished at most (default: twice ``workers``).
        counters: Integers shared with the workers (:func:`report_count`), 0: none.

    Raises:
        ValueError: ``workers``, ``attempts`` or ``window`` below 1.
    """

    def __init__(
        self,
        workers: int,
        *,
        attempts: int = MAX_ATTEMPTS,
        window: int | None = None,
        counters: int = 0,
    ) -> None:
        window = 2 * workers if window is None else window
        for name, value in (("workers", workers), ("attempts", attempts), ("window", window)):
            if value < 1:
                raise ValueError(f"{name} must be >= 1, got {value}")
        self.workers = int(workers)
        self.attempts = int(attempts)
        self.window = int(window)
        self._counts = get_context("spawn").Array("q", counters, lock=False) if counters else None
        self._executor: ProcessPoolExecutor | None = None

    def __enter__(self) -> EpisodePool:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(terminate=exc_type is not None)

    def submit(self, fn: Callable, /, *args, **kwargs) -> Future:
        """Run ``fn(*args, **kwargs)`` in a worker; its future (no retry)."""
        return _submitted(self._pool(), fn, *args, **kwargs)

    def imap_unordered(
        self,
        fn: Callable,
        tasks: Iterable[tuple],
        died: Callable[[int], Any] | None = None,
        tick: Callable[[Sequence[int]], Any] | None = None,
        tick_s: float = 0.5,
    ) -> Iterator[tuple[int, Any]]:
        """``(index, fn(*tasks[index]))`` for every task, as the tasks finish.

        An exception raised by ``fn`` is raised here (the generator then ends). A
        task whose worker process died ``attempts`` times gives ``died(index)``, or
        raises :class:`WorkerDied` if ``died`` is None. The tasks are submitted in
        order, those of a dead pool again before the others. ``tick``, if given, is
        called with the pool's counters (:func:`report_count`) at least every
        ``tick_s`` seconds while tasks run.
        """
        timeout = None if tick is None else float(tick_s)
        tasks = list(tasks)
        tries = [0] * len(tasks)
        pending = list(reversed(range(len(tasks))))  # pop() takes them in order.
        futures: dict[Future, int] = {}

        def retry(index: int) -> Iterator[tuple[int, Any]]:
            if tries[index] < self.attempts:
                pending.append(index)
            elif died is None:
                raise WorkerDied(
                    f"the worker process of task {index} died ({tries[index]} attempts)"
                )
            else:
                yield index, died(index)

        try:
            while pending or futures:
                pool = self._pool()
                broken = False
                while pending and len(futures) < self.window:
                    try:
                        future = _submitted(pool, fn, *tasks[pending[-1]])
                    except BrokenProcessPool:  # Broke since the last wait: its futures say so.
                        broken = True
                        break
                    index = pending.pop()
                    tries[index] += 1
                    futures[future] = index
                finished, _ = (
                    wait(futures, timeout, return_when=FIRST_COMPLETED) if futures else ((), ())
                )
                if tick is not None:
                    tick(self._counts if self._counts is not None else ())
                for future in finished:
                    index = futures.pop(future)
                    try:
                        result = future.result()
                    except BrokenProcessPool:
                        broken = True
                        yield from retry(index)
                        continue
                    yield index, result
                if broken:
                    # Every unfinished task of a broken pool has failed with it.
                    for future, index in futures.items():
                        future.cancel()
                        yield from retry(index)
                    futures.clear()
                    self.close(terminate=True)
        finally:
            for future in futures:
                future.cancel()

    def close(self, terminate: bool = False) -> None:
        """End the workers: wait for them to finish their work, or (``terminate``)
        cancel the queued tasks, terminate the workers and join them (killed after
        :data:`JOIN_TIMEOUT_S`). The next task starts new workers."""
        executor, self._executor = self._executor, None
        if executor is None:
            return
        if not terminate:
            executor.shutdown(wait=True)
            return
        # No public handle on the workers before Python 3.14's terminate_workers().
        processes = list((executor._processes or {}).values())
        executor.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            with contextlib.suppress(OSError, ValueError):
                process.terminate()
        for process in processes:
            with contextlib.suppress(OSError, ValueError):
                process.join(JOIN_TIMEOUT_S)
                if process.is_alive():
                    process.kill()
                    process.join(JOIN_TIMEOUT_S)

    def _pool(self) -> ProcessPoolExecutor:
        if self._executor is None:
            self._executor = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=get_context("spawn"),
                initializer=_start_worker,
                initargs=(os.getpid(), self._counts),
            )
        return self._executor


def balanced_workers(tasks: int, cores: int) -> int:
    r"""Worker processes that finish ``tasks`` runs of equal length soonest on ``cores``.

    With :math:`w` workers the runs go in waves of :math:`w`; a wave of :math:`k`
    runs takes :math:`\max(1, k / C)` run-times on :math:`C` cores (more runs than
    cores share them). The makespan
    :math:`(\lceil n/w \rceil - 1)\max(1, w/C) + \max(1, k_{last}/C)` is minimised
    over :math:`C \le w \le n` (the fewest workers on a tie). Five runs on two cores:
    three workers (waves of 3 and 2: 2.5 run-times), not two (2, 2, 1: 3 run-times).
    """
    tasks, cores = max(1, int(tasks)), max(1, int(cores))
    if tasks <= cores:
        return tasks

    def makespan(w: int) -> float:
        waves = -(-tasks // w)
        last = tasks - w * (waves - 1)
        return (waves - 1) * max(1.0, w / cores) + max(1.0, last / cores)

    return min(range(cores, tasks + 1), key=lambda w: (makespan(w), w))


def worker_count(tasks: int, cores: int, workers: int | None = None) -> int:
    """The worker processes of ``tasks`` runs on ``cores``: ``workers`` if given (at
    most one per run), else :func:`balanced_workers`.

    Raises:
        ValueError: If ``workers`` is given and below 1.
    """
    if workers is None:
        return balanced_workers(tasks, cores)
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    return min(max(1, int(tasks)), int(workers))
