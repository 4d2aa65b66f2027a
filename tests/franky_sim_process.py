"""franky-sim for the tests: a simulated FR3 served in its own process, and its fixture.

``franky-sim -s mujoco`` (franky-sim 1.0.4) runs the FR3 in MuJoCo behind the
libfranka protocol on the first free 127.0.0.X and prints "Connect to the server using
'127.0.0.X' ...". It runs as a separate process: in the client's process its 1 kHz
loop would share the GIL with the test. The fixture waits for that line (at most
:data:`START_TIMEOUT_S`), yields the simulator and, in ``finally``, stops it by PID:
SIGINT, then SIGKILL if it has not exited within :data:`EXIT_TIMEOUT_S`.

franky-sim stands in for the robot's own controller, which runs on its own hardware
whatever the client's machine does: it is started at a higher scheduling priority
(nice :data:`SIMULATOR_NICE`, where the user may raise priorities; otherwise at the
default), so that a loaded test machine slows the client rather than the "robot"
(measured on 2 busy cores, load average 7: 0.30 x real time at nice 0, 0.81 at -10).

Its clock is not lock-stepped to the client: it steps 1 ms of physics and sleeps the
rest, so assertions use the robot's own time (``state.time``), and a test may skip
only when :func:`realtime_factor` measured the simulator running slower than
:data:`MIN_REALTIME_FACTOR` of real time.

Imported by the test modules that need it (not a conftest: nothing else pays for it):
``from franky_sim_process import franky_sim_fixture`` provides the fixture
``franky_sim``. (The module is not named ``franky_sim``: that name is the installed
franky-sim package's, which a test module on ``sys.path`` would shadow.)
"""

from __future__ import annotations

import os
import queue
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest

#: Seconds to wait for franky-sim's host line (it takes 1.1-3.6 s on 2 busy cores).
START_TIMEOUT_S = 20.0
#: Seconds franky-sim gets to exit after SIGINT before SIGKILL.
EXIT_TIMEOUT_S = 2.0
#: Below this real-time factor the simulator is too slow for timing assertions.
MIN_REALTIME_FACTOR = 0.3
#: franky-sim's niceness (negative: a higher priority than the tests' processes).
SIMULATOR_NICE = -10

_HOST_LINE = re.compile(r"Connect to the server using '([^']+)'")

try:
    import franky
except ImportError:  # The tests that need franky-sim skip (see the fixture).
    franky = None

#: The reason tests that need franky skip when it is not installed.
NO_FRANKY = "franky is not installed (pip install franky-control==2.0.0 franky-sim==1.0.4)"


def franky_sim_command() -> list[str]:
    """The ``franky-sim -s mujoco`` command of this interpreter's environment."""
    sibling = Path(sys.executable).with_name("franky-sim")
    exe = str(sibling) if sibling.is_file() else shutil.which("franky-sim")
    if exe is None:
        raise RuntimeError("franky-sim is not installed (pip install franky-sim==1.0.4)")
    return [exe, "-s", "mujoco"]


@dataclass
class FrankySim:
    """A running franky-sim process.

    Attributes:
        process: The process (its PID is the one signalled).
        host: The robot's address, as printed by franky-sim.
        startup_s: Wall time from Popen to the host line, s.
        output: Every line it printed (collected by a reader thread).
    """

    process: subprocess.Popen
    host: str
    startup_s: float
    output: list[str] = field(default_factory=list)

    def kill(self) -> None:
        """SIGKILL now (a simulator that dies without a word), and reap it."""
        if self.process.poll() is None:
            os.kill(self.process.pid, signal.SIGKILL)
        self.process.wait()

    def stop(self) -> int | None:
        """SIGINT, then SIGKILL if it does not exit within :data:`EXIT_TIMEOUT_S`;
        returns its exit code."""
        if self.process.poll() is None:
            os.kill(self.process.pid, signal.SIGINT)
            try:
                self.process.wait(EXIT_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                os.kill(self.process.pid, signal.SIGKILL)
                self.process.wait()
        return self.process.returncode


def _raise_priority() -> None:
    """In the child before it runs franky-sim: nice :data:`SIMULATOR_NICE` if allowed."""
    try:
        os.setpriority(os.PRIO_PROCESS, 0, SIMULATOR_NICE)
    except OSError:  # Not allowed (an unprivileged user): the default priority.
        pass


def start_franky_sim(timeout_s: float = START_TIMEOUT_S) -> FrankySim:
    """Start ``franky-sim -s mujoco`` and wait for its host line.

    Raises:
        RuntimeError: If it exits or prints no host line within ``timeout_s`` (it is
            killed first).
    """
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    start = time.monotonic()
    process = subprocess.Popen(
        franky_sim_command(),
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
        preexec_fn=_raise_priority,
    )
    lines: queue.Queue[str | None] = queue.Queue()
    output: list[str] = []

    def drain() -> None:  # Keeps reading so that the pipe never fills and blocks it.
        assert process.stdout is not None
        for line in process.stdout:
            output.append(line.rstrip("\n"))
            lines.put(line)
        lines.put(None)

    threading.Thread(target=drain, name="franky-sim-output", daemon=True).start()
    deadline = start + timeout_s
    try:
        while True:
            try:
                line = lines.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                raise RuntimeError(
                    f"franky-sim printed no host line within {timeout_s} s: {output[-5:]}"
                ) from None
            if line is None:
                raise RuntimeError(
                    f"franky-sim exited ({process.wait()}) before its host line: {output[-5:]}"
                )
            match = _HOST_LINE.search(line)
            if match:
                return FrankySim(process, match.group(1), time.monotonic() - start, output)
    except BaseException:
        FrankySim(process, "", 0.0, output).stop()
        raise


def realtime_factor(robot, wall_s: float = 0.25) -> float:
    """Robot seconds per wall second over ``wall_s`` (franky's ``state.time``)."""
    t0, w0 = robot.state.time.to_sec(), time.monotonic()
    time.sleep(wall_s)
    t1, w1 = robot.state.time.to_sec(), time.monotonic()
    return (t1 - t0) / (w1 - w0)


def connect(host: str):
    """``franky.Robot`` without real-time scheduling (the default, Enforce, fails on a
    kernel without it)."""
    return franky.Robot(host, realtime_config=franky.RealtimeConfig.Ignore)


def skip_if_slow(robot) -> float:
    """The simulator's real-time factor; skips the test if it is below
    :data:`MIN_REALTIME_FACTOR` (timings then say nothing of the driver)."""
    factor = realtime_factor(robot)
    if factor < MIN_REALTIME_FACTOR:
        pytest.skip(
            f"franky-sim runs at {factor:.2f} x real time (< {MIN_REALTIME_FACTOR}): "
            "the machine is too loaded for timing assertions"
        )
    return factor


@pytest.fixture(name="franky_sim")
def franky_sim_fixture() -> Iterator[FrankySim]:
    """A fresh franky-sim per test (the arm at its start pose), stopped by PID after."""
    if franky is None:
        pytest.skip(NO_FRANKY)
    sim = start_franky_sim()
    try:
        yield sim
    finally:
        sim.stop()
