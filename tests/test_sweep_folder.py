"""The sweep's output folder: one sweep at a time, a dead sweep's lock no obstacle, a
folder that cannot be made refused in one line with nothing left behind."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from qp_servo.cli import sweep as command
from qp_servo.sweep import InvalidSweep, load_spec, run_sweep
from qp_servo.sweep.folder import LOCK_FILE, FolderError, FolderInUse, hold_folder

SPEC = """\
controllers = ["pinv"]
scenarios = ["circle"]
seeds = 1
[set]
duration_s = 0.5
kinematic = true
width = 160
height = 120
"""


def _spec(tmp_path: Path):
    path = tmp_path / "spec.toml"
    path.write_text(textwrap.dedent(SPEC))
    return load_spec(path)


def _hold_in_other_process(lock: Path) -> subprocess.Popen:
    """A process that holds ``lock`` as a sweep does (flock, its pid in the file)."""
    code = (
        "import fcntl, os, sys, time\n"
        f"fd = os.open({str(lock)!r}, os.O_RDWR | os.O_CREAT)\n"
        "fcntl.flock(fd, fcntl.LOCK_EX)\n"
        "os.write(fd, str(os.getpid()).encode())\n"
        "print('held', flush=True)\n"
        "time.sleep(60)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_a_folder_held_by_a_live_sweep_is_refused_and_a_dead_ones_lock_is_not(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    proc = _hold_in_other_process(out / LOCK_FILE)
    try:
        with pytest.raises(
            FolderInUse, match=rf"{out} is in use by another sweep \(pid {proc.pid}\)"
        ):
            run_sweep(_spec(tmp_path), out, jobs=1, progress=False)
        assert sorted(p.name for p in out.iterdir()) == [LOCK_FILE]  # Nothing written.
    finally:
        proc.kill()
        proc.wait(10)
    # Killed: the kernel released its lock; the file it left does not block.
    assert (out / LOCK_FILE).exists()
    with hold_folder(out):
        assert (out / LOCK_FILE).read_text().strip() == str(os.getpid())
    assert not (out / LOCK_FILE).exists()


def test_one_holder_at_a_time_within_a_process_too(tmp_path):
    out = tmp_path / "a" / "b"
    with hold_folder(out):
        with pytest.raises(FolderInUse, match=str(out)):
            with hold_folder(out):
                pass
    # Made for the sweep, left empty: removed, up to the first folder that existed.
    assert not (tmp_path / "a").exists()
    assert issubclass(FolderInUse, FolderError) and issubclass(FolderError, InvalidSweep)


def test_a_folder_that_cannot_be_made_is_a_named_error(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(FolderError, match=r"cannot create the sweep folder .*file/x"):
        run_sweep(_spec(tmp_path), tmp_path / "file" / "x", jobs=1, progress=False)


@pytest.mark.skipif(
    not Path("/sys").is_dir() or not os.access("/sys", os.W_OK) or Path("/sys/x").exists(),
    reason="needs /sys that looks writable (as root) but refuses a folder",
)
def test_sweep_out_in_sys_is_one_line_and_exit_2(tmp_path, capsys):
    path = tmp_path / "spec.toml"
    path.write_text(textwrap.dedent(SPEC))
    assert command.main([str(path), "--out", "/sys/x", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(
        "qp-servo: error: cannot create the sweep folder /sys/x"
    )
    assert not Path("/sys/x").exists()
