"""The one process pool (qp_servo.runs.pool): results as they finish, a dead worker's
tasks submitted again, workers ended on the way out, signals left to the parent."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from qp_servo.runs.pool import (
    EXIT_TERMINATED,
    EpisodePool,
    Terminated,
    WorkerDied,
    report_count,
    sigterm_as_interrupt,
)


def _square(x: int) -> int:
    return x * x


def _square_dying_once(x: int, flags: str) -> int:
    """Kills its worker process the first time it runs ``x == 2``."""
    flag = Path(flags) / str(x)
    if x == 2 and not flag.exists():
        flag.touch()
        os._exit(1)
    return x * x


def _count_then_wait(slot: int, count: int, release: str) -> int:
    """Reports ``count`` in its slot, then waits (10 s at most) for ``release`` to exist."""
    report_count(slot, count)
    deadline = time.monotonic() + 10.0
    while not Path(release).exists() and time.monotonic() < deadline:
        time.sleep(0.01)
    return count


def _die() -> None:
    os._exit(1)


def _fail(x: int) -> int:
    raise ValueError(f"bad {x}")


def _dispositions() -> tuple[int, int]:
    return int(signal.getsignal(signal.SIGINT)), int(signal.getsignal(signal.SIGTERM))


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


@pytest.mark.slow
@pytest.mark.realtime  # Signals: not beside other tests.
def test_results_come_with_their_index_and_workers_leave_signals_to_the_parent():
    with EpisodePool(2) as pool:
        results = dict(pool.imap_unordered(_square, [(x,) for x in range(5)]))
        dispositions = pool.submit(_dispositions).result()
    assert results == {x: x * x for x in range(5)}
    # SIGINT ignored (Ctrl-C is for the parent), SIGTERM's default action: it ends them.
    assert dispositions == (int(signal.SIG_IGN), int(signal.SIG_DFL))


@pytest.mark.slow
def test_a_dead_worker_restarts_the_pool_and_its_tasks_run_again(tmp_path):
    """Task 2 kills its worker once: the pool is started again, task 2 and the task
    that was waiting with it (3) are submitted again, every result arrives."""
    with EpisodePool(1, window=2) as pool:
        results = dict(
            pool.imap_unordered(_square_dying_once, [(x, str(tmp_path)) for x in range(5)])
        )
    assert results == {x: x * x for x in range(5)}
    assert (tmp_path / "2").exists()


@pytest.mark.slow
def test_a_task_whose_worker_always_dies_gives_up_after_its_attempts():
    with EpisodePool(1, attempts=2) as pool:
        rows = list(pool.imap_unordered(_die, [()], died=lambda i: f"task {i} died"))
        assert rows == [(0, "task 0 died")]
        with pytest.raises(WorkerDied, match=r"task 0 died \(2 attempts\)"):
            list(pool.imap_unordered(_die, [()]))


@pytest.mark.slow
def test_an_exception_in_a_task_is_raised_here():
    with pytest.raises(ValueError, match="bad 1"):
        with EpisodePool(1) as pool:
            list(pool.imap_unordered(_fail, [(1,)]))


@pytest.mark.slow
@pytest.mark.realtime  # Signals: not beside other tests.
def test_an_interrupt_ends_the_workers_at_once():
    """Leaving the block on an exception terminates and joins the workers, also one
    busy with a long task: none is left."""
    start = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        with EpisodePool(2) as pool:
            pids = {pid for _, pid in pool.imap_unordered(os.getpid, [(), ()])}
            pool.submit(time.sleep, 60)
            time.sleep(0.5)  # The sleep has started in a worker.
            raise KeyboardInterrupt
    assert time.monotonic() - start < 30
    assert all(_gone(pid) for pid in pids)


def test_bad_sizes_are_refused():
    for kwargs in ({"workers": 0}, {"workers": 1, "attempts": 0}, {"workers": 1, "window": 0}):
        with pytest.raises(ValueError, match="must be >= 1"):
            EpisodePool(**kwargs)


def test_sigterm_as_interrupt_raises_terminated_once_and_restores_the_handler():
    before = signal.getsignal(signal.SIGTERM)
    assert issubclass(Terminated, KeyboardInterrupt) and EXIT_TERMINATED == 143
    during_cleanup = None
    with pytest.raises(Terminated):
        with sigterm_as_interrupt():
            try:
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(10)  # Interrupted at once.
            finally:
                during_cleanup = signal.getsignal(signal.SIGTERM)
    assert during_cleanup == signal.SIG_IGN  # A second SIGTERM cannot cut the clean-up.
    assert signal.getsignal(signal.SIGTERM) is before


def _children_busy(proc: subprocess.Popen, count: int, timeout_s: float) -> list[int]:
    """The pids the ``count`` busy workers of ``proc`` print (``busy PID``)."""
    pids: list[int] = []
    deadline = time.monotonic() + timeout_s
    while len(pids) < count and time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        if line.startswith("busy "):
            pids.append(int(line.split()[1]))
    return pids


def _alive(pid: int) -> bool:
    """Running (not gone, not a zombie waiting for a parent to reap it)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state != "Z"


@pytest.mark.slow
@pytest.mark.realtime  # Signals and the wall clock: not beside other tests.
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_busy_workers_end_when_their_parent_is_killed():
    """SIGKILL of the process that owns the pool (nothing of it runs to clean up):
    its workers, each busy in a long task, end within seconds instead of running on."""
    busy = "import os, time; print('busy', os.getpid(), flush=True); time.sleep(60)"
    script = (
        "import time\n"
        "from qp_servo.runs.pool import EpisodePool\n"
        "with EpisodePool(2) as pool:\n"
        f"    futures = [pool.submit(exec, {busy!r}) for _ in range(2)]\n"
        "    time.sleep(60)\n"
    )
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    proc = subprocess.Popen(
        [sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, env=env
    )
    pids: list[int] = []
    try:
        pids = _children_busy(proc, 2, timeout_s=60)
        assert len(pids) == 2, "the workers did not start"
        proc.kill()
        proc.wait(10)
        deadline = time.monotonic() + 10
        while any(_alive(p) for p in pids) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not [p for p in pids if _alive(p)], "workers outlived their parent"
    finally:
        proc.kill()
        proc.wait(10)
        for pid in pids:  # Before the fix they would sleep on for a minute.
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)


@pytest.mark.slow  # A spawned worker, as the other pool tests.
def test_a_task_reports_its_count_to_the_parent_while_it_runs(tmp_path):
    """The task counts into its slot (a step count, for a progress bar); the parent's
    tick reads it while the task still runs, and only then lets it end."""
    release = tmp_path / "release"
    seen: list[list[int]] = []

    def tick(counts) -> None:
        seen.append(list(counts))
        if counts[1] == 7:
            release.touch()

    with EpisodePool(1, counters=2) as pool:
        results = list(
            pool.imap_unordered(_count_then_wait, [(1, 7, str(release))], tick=tick, tick_s=0.01)
        )
    assert results == [(0, 7)]
    assert [0, 7] in seen  # Seen before the result: the task was waiting for the tick.
