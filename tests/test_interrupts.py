"""SIGTERM and Ctrl-C on ``qp-servo compare`` and ``sweep``: the command exits (143 or
130), no process of its group outlives it, compare leaves no part file and the sweep
keeps its finished rows. Each command runs in its own session (its own process group,
as a shell's job is) and is signalled once its runs have started."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from ctrl_c import default_ctrl_c

from qp_servo.sweep import read_rows

# Long, and on the wall clock (signals, franky-sim, real-time loops): CI runs these alone.
pytestmark = [pytest.mark.slow, pytest.mark.realtime]

REPO = Path(__file__).resolve().parents[1]
SMALL = ["--duration", "2", "--kinematic", "--width", "160", "--height", "120"]
#: Seconds the command may take to exit once signalled (two shared cores).
EXIT_WITHIN_S = 10.0
#: Seconds its group may take to empty: the resource tracker exits with the workers,
#: and is reaped by PID 1.
GONE_WITHIN_S = 5.0


def _start(tmp_path: Path, *argv: str) -> subprocess.Popen:
    env = dict(os.environ, MUJOCO_GL="egl")
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    # Files, not pipes: a worker left alive would hold a pipe open.
    return subprocess.Popen(
        [sys.executable, "-m", "qp_servo", *argv],
        env=env,
        stdout=(tmp_path / "stdout").open("w"),
        stderr=(tmp_path / "stderr").open("w"),
        start_new_session=True,
        preexec_fn=default_ctrl_c,
    )


def _wait_for(found, proc: subprocess.Popen, timeout: float = 120.0) -> None:
    end = time.monotonic() + timeout
    while not found():
        if proc.poll() is not None:
            pytest.fail(f"the command ended before the signal: {proc.returncode}")
        if time.monotonic() > end:
            os.killpg(proc.pid, signal.SIGKILL)
            pytest.fail("the runs did not start in time")
        time.sleep(0.05)


def _signal(proc: subprocess.Popen, sig: int, group: bool) -> tuple[int, float, float]:
    """Send ``sig`` (to the group, as Ctrl-C does, or to the command alone, as
    ``kill PID`` does); the exit code, the seconds to exit, then to an empty group."""
    start = time.monotonic()
    (os.killpg if group else os.kill)(proc.pid, sig)
    try:
        code = proc.wait(timeout=EXIT_WITHIN_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        pytest.fail(f"no exit within {EXIT_WITHIN_S} s")
    exited = time.monotonic() - start
    while True:
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            return code, exited, time.monotonic() - start
        if time.monotonic() - start > exited + GONE_WITHIN_S:
            os.killpg(proc.pid, signal.SIGKILL)
            pytest.fail(f"processes of the group alive {GONE_WITHIN_S} s after the exit")
        time.sleep(0.05)


def _parts(out: Path) -> list[str]:
    return sorted(p.name for p in out.glob(".part-*.rrd"))


@pytest.mark.parametrize(
    ("sig", "group", "code"),
    [(signal.SIGTERM, False, 143), (signal.SIGINT, True, 130)],
    ids=["sigterm", "ctrl-c"],
)
def test_a_signalled_compare_ends_its_workers_and_removes_its_parts(tmp_path, sig, group, code):
    out = tmp_path / "out"
    proc = _start(tmp_path, "compare", "--out", str(out), "--jobs", "2", "--quiet", *SMALL)
    _wait_for(lambda: _parts(out), proc)
    started = _parts(out)
    got, exited, gone = _signal(proc, sig, group)
    err = (tmp_path / "stderr").read_text()
    print(f"{sig.name} after {started}: exit {got} in {exited:.2f} s, group gone in {gone:.2f} s")
    assert got == code, err
    assert _parts(out) == []
    assert not (out / "metrics.json").exists()


def test_a_sigterm_ends_the_sweep_and_keeps_its_finished_rows(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(
        textwrap.dedent(
            """\
            controllers = ["qp"]
            scenarios = ["circle"]
            seeds = 12
            [set]
            duration_s = 0.5
            kinematic = true
            width = 160
            height = 120
            """
        )
    )
    out = tmp_path / "out"
    proc = _start(tmp_path, "sweep", str(spec), "--out", str(out), "--jobs", "2", "--quiet")
    _wait_for(lambda: len(list((out / "runs").glob("*.parquet"))) >= 2, proc)
    got, exited, gone = _signal(proc, signal.SIGTERM, group=False)
    err = (tmp_path / "stderr").read_text()
    rows = read_rows(out)
    print(f"SIGTERM: exit {got} in {exited:.2f} s, group gone in {gone:.2f} s, {len(rows)} rows")
    assert got == 143, err
    assert "--resume" in err.strip().splitlines()[-1]
    assert 2 <= len(rows) < 12
    assert len(pq.read_table(out / "runs.parquet")) == len(rows)


def _script(tmp_path: Path, source: str) -> subprocess.Popen:
    """``python -c source`` in its own session, stdout a pipe, stderr a file."""
    env = dict(os.environ, MUJOCO_GL="egl")
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(source)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=(tmp_path / "stderr").open("w"),
        text=True,
        start_new_session=True,
        preexec_fn=default_ctrl_c,
    )


def test_ctrl_c_while_the_command_line_starts_is_one_line(tmp_path):
    """The console script's entry imports nothing heavy (the package is lazy) and
    imports the commands inside its Ctrl-C handling: an interrupt while they import
    (held there by a finder that sleeps, for the test) ends with the one line and 130."""
    proc = _script(
        tmp_path,
        """
        import sys, time
        from qp_servo.cli import entry
        assert "qp_servo.cli.main" not in sys.modules and "mujoco" not in sys.modules

        class Slow:  # Holds the import of the commands until the signal comes.
            def find_spec(self, name, path=None, target=None):
                if name == "qp_servo.cli.main":
                    print("importing", flush=True)
                    time.sleep(60)

        sys.meta_path.insert(0, Slow())
        sys.exit(entry.main(["list"]))
        """,
    )
    assert proc.stdout.readline() == "importing\n"
    code, _, _ = _signal(proc, signal.SIGINT, group=True)
    assert code == 130
    assert (tmp_path / "stderr").read_text() == "qp-servo: interrupted\n"


#: Seconds after a worker is spawned at which it is importing (its interpreter's start
#: takes tens of ms, the imports before its initializer a few tenths of a second).
WORKER_STARTING_S = 0.15


def test_ctrl_c_while_a_worker_starts_does_not_end_it(tmp_path):
    """A Ctrl-C reaches a worker while it imports, before its initializer has set
    SIGINT aside: it is started with SIGINT blocked, so it is not ended (with a
    KeyboardInterrupt traceback of its own) and runs its task."""
    proc = _script(
        tmp_path,
        f"""
        import multiprocessing, os, signal, time
        from qp_servo.runs.pool import EpisodePool

        with EpisodePool(1) as pool:
            future = pool.submit(os.getpid)
            (worker,) = multiprocessing.active_children()
            time.sleep({WORKER_STARTING_S})
            os.kill(worker.pid, signal.SIGINT)
            print("ran in the worker:", future.result() == worker.pid, flush=True)
        """,
    )
    out, _ = proc.communicate(timeout=120)
    assert out == "ran in the worker: True\n", (tmp_path / "stderr").read_text()
    assert proc.returncode == 0
    assert "Traceback" not in (tmp_path / "stderr").read_text()
