"""Smoke tests of ``benchmarks/robustness.py`` and ``benchmarks/soak.py``.

Each runs in ``--quick`` mode shrunk further (1 s episodes, 3 s of soak) and writes
JSON; only the shape of that JSON is checked, never the numbers' values.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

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


def test_robustness_quick_json(tmp_path):
    data, stdout = _run("robustness.py", tmp_path, "--duration", "1")
    assert data["benchmark"] == "robustness"
    assert data["workers"] == 2
    assert data["scenario"]["name"] == "circle" and data["scenario"]["duration_s"] == 1.0
    presets = data["presets"]
    conditions = [c["name"] for c in data["conditions"]]
    assert presets == ["paper-a", "paper-b", "paper-c", "qp", "qp-triangle"]
    assert conditions[0] == "clean" and len(conditions) >= 3
    assert len(data["runs"]) == len(presets) * len(conditions)
    assert set(data["results"]) == set(presets)
    for preset in presets:
        assert set(data["results"][preset]) == set(conditions)
        for condition in conditions:
            r = data["results"][preset][condition]
            for key in (
                "joint_limit_violations",
                "velocity_limit_violations",
                "target_lost_steps",
                "solver_failures",
                "steps",
            ):
                assert _is_count(r[key]), (preset, condition, key, r[key])
            assert r["steps"] == 50
            for key in ("jitter_rad_s2", "jitter_rad_s2_steady", "wall_time_s"):
                assert _is_number(r[key]) and r[key] >= 0.0, (preset, condition, key)
            for key in (
                "center_error_px_steady",
                "center_error_px_steady_max",
                "depth_error_m_steady",
            ):
                assert r[key] is None or (_is_number(r[key]) and r[key] >= 0.0), (key, r[key])
    overrides = {c["name"]: c["overrides"] for c in data["conditions"]}
    assert overrides["clean"] == {}
    for table in ("centre error", "depth error", "Jitter", "Violations"):
        assert table in stdout
    assert stdout.count("| qp |") == 4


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
