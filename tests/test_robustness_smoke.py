"""Smoke test of ``benchmarks/soak.py`` (robustness is a sweep spec now:
``benchmarks/specs/robustness.toml``).

Each runs in ``--quick`` mode shrunk further (1 s episodes, 3 s of soak) and writes
JSON; only the shape of that JSON is checked, never the numbers' values.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # Long: CI runs it after the default suite.

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
TIMEOUT_S = 120


def _run(script: str, tmp_path: Path, *extra: str) -> tuple[dict, str]:
    out = tmp_path / f"{Path(script).stem}.json"
    cmd = [sys.executable, str(BENCHMARKS / script), "--quick", "--json", str(out), *extra]
    proc = subprocess.run(
        cmd, capture_output=True, text=True, timeout=TIMEOUT_S, cwd=BENCHMARKS.parent
    )
    assert proc.returncode == 0, f"{script} failed:\n{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}"
    assert proc.stderr.strip(), f"{script} printed no progress"
    return json.loads(out.read_text(encoding="utf-8")), proc.stdout


def _is_count(x) -> bool:
    return isinstance(x, int) and not isinstance(x, bool) and x >= 0


def _is_number(x) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def test_soak_quick_json(tmp_path):
    data, stdout = _run("soak.py", tmp_path, "--minutes", "0.05", "--sample-every", "20")
    assert data["benchmark"] == "soak" and data["controller"] == "qp"
    assert data["steps"] == 150 and data["scenario"]["kinematic"] is False
    assert _is_number(data["wall_time_s"]) and data["wall_time_s"] > 0.0
    for key in (
        "nonfinite_command_steps",
        "nonfinite_state_steps",
        "joint_limit_violations",
        "velocity_limit_violations",
        "target_lost_steps",
        "solver_failures",
    ):
        assert _is_count(data["faults"][key]), key
    assert sum(data["faults"]["status_counts"].values()) == 150
    memory = data["memory"]
    for key in ("rss_mb_start", "rss_mb_end", "rss_mb_max", "rss_slope_mb_per_10k_steps"):
        assert _is_number(memory[key]), key
    assert memory["rss_mb_max"] >= memory["rss_mb_end"] > 0.0
    steps = [s for s, _ in memory["rss_samples"]]
    assert steps[0] == 0 and steps[-1] == 149 and steps == sorted(steps)
    assert len(data["joints"]["q_min"]) == 6 and len(data["tracking"]["windows"]) >= 1
    assert "RSS" in stdout
