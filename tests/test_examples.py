"""The README's Python example and every script in examples/ run as written."""

import ast
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # Long: CI runs it after the default suite.

ROOT = Path(__file__).resolve().parent.parent

#: What each example prints, as its docstring's ``Run:`` line says: patterns its output
#: must hold (a new example needs its entry here).
PRINTS = {
    "own_loop.py": (r"t = 1\.50 s  centre error +\d+\.\d+ px",),
    "live_simulated.py": (
        r"t = 3\.\d+ s  centre error +\d+\.\d+ px",
        r"\d+ periods at 50 Hz, \d+ late periods",
        r"latency p50 \d+\.\d ms, p99 \d+\.\d ms",
        r"stopped: duration, at rest: True",
    ),
    "calibrate_simulated.py": (
        r"12 views of the board",
        r"reprojection RMS \d\.\d{3} px",
        r"errors against the truth: fx [+-]\d\.\d{3} %.* undistortion \d\.\d{3} px",
        r"mount error against the truth \d+\.\d\d mm, \d\.\d{3} deg",
    ),
}
EXAMPLES = sorted((ROOT / "examples").glob("*.py"))


def test_readme_python_example_runs_verbatim():
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "the README has a Python example"
    namespace: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)  # noqa: S102
    assert namespace["result"].metrics["center_error_px_steady"] < 1.0


def test_every_example_says_how_to_run_it_and_what_it_prints():
    assert set(PRINTS) == {p.name for p in EXAMPLES}, "PRINTS names every example, no other"
    for script in EXAMPLES:
        doc = ast.get_docstring(ast.parse(script.read_text())) or ""
        assert f"Run: python examples/{script.name}  (prints " in doc, script.name


@pytest.mark.parametrize("script", EXAMPLES, ids=lambda p: p.name)
def test_example_runs_without_a_warning_and_prints_what_it_says(script):
    """As a user runs it: no MUJOCO_GL in the environment (an example may import mujoco
    before qp_servo, a supported order), nothing on stderr but its own output, and the
    output its docstring promises (:data:`PRINTS`)."""
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    proc = subprocess.run(
        [sys.executable, str(script)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Warning" not in proc.stderr, proc.stderr[-2000:]
    for pattern in PRINTS[script.name]:
        assert re.search(pattern, proc.stdout), f"{pattern!r} not in:\n{proc.stdout}"
