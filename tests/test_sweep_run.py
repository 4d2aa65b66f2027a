"""Sweeps that run: local processes, a real Dask LocalCluster, errors, interruption
and resume. Runs are 0.5 s, kinematic, 160x120."""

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

from qp_servo.cli import sweep as command
from qp_servo.sweep import comparable, load_spec, read_rows, run_sweep, summarise
from qp_servo.sweep.engine import SweepStatus

pytestmark = pytest.mark.slow  # Long: CI runs it after the default suite.

pytest.importorskip("distributed")

REPO = Path(__file__).resolve().parents[1]
SMALL = """\
scenarios = ["circle"]
[set]
duration_s = {duration}
kinematic = true
width = 160
height = 120
"""


def _spec(tmp_path, body: str, duration: float = 0.5, name: str = "spec.toml"):
    """``body``'s top-level keys, then the small runs' [set], then ``body``'s [grid]."""
    top, sep, grid = textwrap.dedent(body).partition("[grid]")
    path = tmp_path / name
    path.write_text(top + SMALL.format(duration=duration) + sep + grid)
    return load_spec(path)


def _env() -> dict:
    env = dict(os.environ, MUJOCO_GL="egl")
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


def test_local_sweep_rows_and_summary(tmp_path):
    spec = _spec(
        tmp_path,
        """\
        controllers = ["qp"]
        seeds = 2
        [grid]
        trajectory = ["static", "static:shift=3;0;0"]
        """,
    )
    seen: list[SweepStatus] = []
    record = [{"seed": "0", "trajectory": "static"}]  # As `--record seed=0,...` gives.
    result = run_sweep(spec, tmp_path / "out", jobs=2, progress=seen.append, record=record)
    assert (result.total, result.ran, result.failed) == (4, 4, 2)
    assert [s.done for s in seen] == [1, 2, 3, 4] and seen[-1].left == 0
    # The time left: the finished runs' mean time over the 2 workers, updated with each
    # run (the elapsed time would count the workers' start-up in every run).
    for k, status in enumerate(seen, 1):
        mean = sum(s.last["wall_s"] for s in seen[:k]) / k
        assert status.eta_s == pytest.approx(mean * status.left / 2)
    rows = pq.read_table(tmp_path / "out" / "runs.parquet").to_pylist()
    assert len(rows) == 4
    assert [r["cell_index"] for r in rows] == [0, 1, 2, 3]
    good, bad = rows[0], rows[2]
    for key in ("controller", "scenario", "seed", "trajectory", "wall_s", "host", "error"):
        assert key in good
    from qp_servo.metrics import METRIC_KEYS

    assert set(METRIC_KEYS) <= set(good)
    assert good["error"] == "" and good["trajectory"] == "static" and good["steps"] == 25
    # A target 3 m to the side is out of view at the start: that run raises, its row
    # says why and the sweep goes on.
    assert bad["trajectory"] == "static:shift=3;0;0" and bad["mae_px"] is None
    assert bad["error"].startswith("SceneError:") and "out of view" in bad["error"]
    recordings = list((tmp_path / "out" / "recordings").glob("*.rrd"))
    assert [p.stem for p in recordings] == [good["cell_id"]]
    summary = summarise(tmp_path / "out", plots=False)
    by_value = {c["condition"]["trajectory"]: c for c in summary["conditions"]}
    assert by_value["static:shift=3;0;0"]["controllers"]["qp"]["errors"] == 2
    assert by_value["static"]["controllers"]["qp"]["metrics"]["mae_px"]["n"] == 2
    text = (tmp_path / "out" / "summary.md").read_text()
    assert "## Success rate" in text and "(2 errors)" in text


def test_identical_rows_locally_and_on_a_local_cluster(tmp_path):
    """The issue's check: 2 controllers x 3 noise levels x 5 seeds, local processes
    and a Dask LocalCluster of 2 worker processes give the same rows (timings aside)."""
    spec = _spec(
        tmp_path,
        """\
        controllers = ["paper-c", "qp"]
        seeds = 5
        [grid]
        pixel_noise_px = [0.0, 0.5, 1.0]
        """,
    )
    run_sweep(spec, tmp_path / "local", jobs=2, progress=False)
    run_sweep(spec, tmp_path / "dask", cluster="local:2", progress=False)
    local = {r["cell_id"]: comparable(r) for r in read_rows(tmp_path / "local")}
    dask = {r["cell_id"]: comparable(r) for r in read_rows(tmp_path / "dask")}
    assert len(local) == 30 and local.keys() == dask.keys()
    assert all(r["error"] == "" for r in local.values())
    for cell_id, row in local.items():
        assert row == dask[cell_id]


def _start_cli(spec_path: Path, out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "qp_servo", "sweep", str(spec_path), "--out", str(out)]
        + ["--quiet", "--no-plots", *extra],
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=default_ctrl_c,
    )


def _wait_rows(out: Path, count: int, proc: subprocess.Popen, timeout: float = 60.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if len(list((out / "runs").glob("*.parquet"))) >= count:
            return
        if proc.poll() is not None:
            pytest.fail(f"sweep ended early: {proc.communicate()}")
        time.sleep(0.05)
    pytest.fail("no rows in time")


BODY_12 = """\
controllers = ["qp"]
seeds = 12
"""


@pytest.mark.realtime  # Signals and kills on the wall clock: alone.
def test_sigkill_keeps_readable_rows_and_resume_completes(tmp_path):
    spec = _spec(tmp_path, BODY_12)
    out = tmp_path / "out"
    proc = _start_cli(Path(spec.source), out, "--jobs", "1")
    _wait_rows(out, 3, proc)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = {r["cell_id"]: r for r in read_rows(out)}  # Every per-run file is readable.
    assert 3 <= len(before) < 12
    if (out / "runs.parquet").exists():
        pq.read_table(out / "runs.parquet")
    ran: list[str] = []
    result = run_sweep(spec, out, resume=True, jobs=2, progress=lambda s: ran.append(s.last))
    assert result.skipped == len(before) and result.ran == 12 - len(before)
    assert not {r["cell_id"] for r in ran} & before.keys()  # No finished cell ran again.
    after = pq.read_table(out / "runs.parquet").to_pylist()
    assert sorted(r["seed"] for r in after) == list(range(12))
    for row in after:  # The finished rows are the very same (same process, same time).
        if row["cell_id"] in before:
            assert row == before[row["cell_id"]]


@pytest.mark.realtime  # Signals and kills on the wall clock: alone.
def test_ctrl_c_writes_runs_parquet_and_asks_for_resume(tmp_path, capsys):
    spec = _spec(tmp_path, BODY_12)
    out = tmp_path / "out"
    proc = _start_cli(Path(spec.source), out, "--jobs", "1")
    _wait_rows(out, 2, proc)
    os.killpg(proc.pid, signal.SIGINT)  # What Ctrl-C sends: the whole process group.
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "--resume" in err.strip().splitlines()[-1]
    table = pq.read_table(out / "runs.parquet").to_pylist()
    assert len(table) == len(read_rows(out)) >= 2
    # Without --resume the folder is refused; with it the sweep completes.
    proc = _start_cli(Path(spec.source), out)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and "pass --resume" in err
    proc = _start_cli(Path(spec.source), out, "--resume", "--jobs", "2")
    stdout, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert f"{len(table)} already done" in stdout
    assert len(pq.read_table(out / "runs.parquet")) == 12
    assert (out / "summary.md").is_file() and (out / "summary.json").is_file()


def test_resume_refuses_rows_of_another_spec(tmp_path):
    """A folder whose rows are not cells of the spec (it changed since) is refused
    before any run: resuming would mix stale runs into the summary."""
    from qp_servo.sweep.spec import InvalidSweep

    out = tmp_path / "out"
    first = _spec(tmp_path, 'controllers = ["paper-a"]\nseeds = 1\n', duration=0.2)
    run_sweep(first, out, jobs=1, progress=False)
    changed = _spec(tmp_path, 'controllers = ["paper-a"]\nseeds = 1\n', duration=0.3, name="b.toml")
    with pytest.raises(InvalidSweep, match="1 rows that are not cells of this spec"):
        run_sweep(changed, out, resume=True, jobs=1, progress=False)
    assert len(read_rows(out)) == 1  # Nothing ran, nothing was removed.


def _ppid(pid: int) -> int:
    return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.realtime  # Signals and kills on the wall clock: alone.
def test_killing_a_worker_of_a_real_cluster_loses_no_row(tmp_path):
    """A scheduler and two workers as separate processes; one worker is SIGKILLed (with
    its nanny) once rows come in: its tasks are rescheduled on the other worker."""
    dask = str(Path(sys.executable).parent / "dask")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    logs = tmp_path / "logs"
    logs.mkdir()
    procs = []

    def start(name, *args):
        log = (logs / f"{name}.log").open("w")
        procs.append(
            subprocess.Popen(
                [dask, *args], env=_env(), stdout=log, stderr=log, start_new_session=True
            )
        )
        return procs[-1]

    try:
        start(
            "scheduler", "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"
        )
        workers = [
            start(
                f"worker{i}",
                "worker",
                address,
                "--nworkers",
                "1",
                "--nthreads",
                "1",
                "--no-dashboard",
            )
            for i in range(2)
        ]
        spec = _spec(
            tmp_path,
            """\
            controllers = ["paper-c", "qp"]
            seeds = 8
            """,
            duration=1.5,
        )
        killed: dict = {}
        from qp_servo.sweep import connect

        with connect(address) as client:
            client.wait_for_workers(2, timeout=60)
            pids = client.run(os.getpid)  # Worker address -> pid.
            victim = next(a for a, pid in pids.items() if _ppid(pid) == workers[0].pid)

            def on_row(status: SweepStatus) -> None:
                if status.done == 2 and not killed:
                    killed["in_flight"] = len(client.processing()[victim])
                    os.killpg(workers[0].pid, signal.SIGKILL)  # The worker and its nanny.
                    killed["rows_before"] = status.done

            result = run_sweep(spec, tmp_path / "out", client=client, progress=on_row)
        rows = read_rows(tmp_path / "out")
        assert killed and workers[0].wait(timeout=10) == -signal.SIGKILL
        assert killed["in_flight"] >= 1  # The killed worker had tasks to lose.
        assert result.ran == 16 and result.failed == 0
        assert len(rows) == 16 and all(r["error"] == "" for r in rows)
        by_victim = sum(r["pid"] == pids[victim] for r in rows)
        assert by_victim <= killed["rows_before"]  # Its unfinished tasks ran elsewhere.
        print(
            f"killed worker pid {pids[victim]} with {killed['in_flight']} tasks assigned "
            f"after {killed['rows_before']} rows; it finished {by_victim} rows, the other "
            f"worker {16 - by_victim}"
        )
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)


def test_a_second_sweep_on_the_folder_of_a_running_one_is_refused(tmp_path, capsys):
    """While a sweep runs, another on its folder (even with --resume, which would run
    the cells left) ends with one line and exit 2; the first completes its rows."""
    spec = _spec(tmp_path, 'controllers = ["pinv"]\nseeds = 2\n')
    out = tmp_path / "out"
    codes: list[int] = []

    def start_another(status: SweepStatus) -> None:
        if status.done == 1:
            argv = [str(tmp_path / "spec.toml"), "--out", str(out), "--resume", "--quiet"]
            codes.append(command.main([*argv, "--jobs", "1", "--no-plots"]))

    result = run_sweep(spec, out, jobs=1, progress=start_another)
    assert codes == [2]
    assert capsys.readouterr().err.strip().splitlines() == [
        f"qp-servo: error: {out} is in use by another sweep (pid {os.getpid()}): wait for "
        "it to end, or choose another --out"
    ]
    assert (result.ran, result.failed) == (2, 0) and len(read_rows(out)) == 2
