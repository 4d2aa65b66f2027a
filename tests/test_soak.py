"""A one-minute soak of the ``qp`` preset: no faults, tracking holds, memory stays flat.

The full version is ``python benchmarks/soak.py`` (10 simulated minutes); this runs the
same code (``run_soak``) on 3,000 steps (60 s at 50 Hz), dynamic, rendered at the
default 640x480, recording off, on the soak's pseudo-random 3-D trajectory.

Thresholds, from what the code measured on this run (deterministic for its seed):

- centre error after the 500-step warm-up: mean 0.38 px and max 0.81 px were measured;
  the test allows a mean of 1.5 px and a max of 3 px (about 4x margin; ``qp`` without
  feed-forward keeps about 15 px on the reference circle);
- RSS growth from step 500 to the end: 2.2 MB was measured, most of it the loop's own
  per-step metrics series (kept by design, about 0.5 KB a step with allocator
  overhead; with that series trimmed, ``benchmarks/soak.py --trim-series``, the loop
  grows by 0.08 MB per 10,000 steps). The bound, 20 MB, is 9x the measurement, and is
  still small against a real leak: keeping one 640x480 RGB frame (0.9 MB) per step
  would add over 2 GB, and 8 KB per step would already reach it.

The test takes about 25-35 s (the episode runs at 90-120 steps/s on 2 shared cores).
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # Long: CI runs it after the default suite.

SOAK_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "soak.py"
STEPS = 3000
WARMUP_STEPS = 500
MAX_MEAN_CENTER_PX = 1.5
MAX_CENTER_PX = 3.0
MAX_RSS_GROWTH_MB = 20.0


def _load_soak():
    spec = importlib.util.spec_from_file_location("qp_servo_soak_benchmark", SOAK_PATH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def report() -> dict:
    soak = _load_soak()
    return soak.run_soak(minutes=STEPS / 50.0 / 60.0, sample_every=100, warmup_steps=WARMUP_STEPS)


def test_soak_runs_every_step(report):
    assert report["steps"] == STEPS
    assert report["scenario"]["kinematic"] is False
    assert (report["scenario"]["width"], report["scenario"]["height"]) == (640, 480)
    assert sum(report["faults"]["status_counts"].values()) == STEPS


def test_soak_has_no_faults(report):
    faults = report["faults"]
    assert faults["nonfinite_command_steps"] == 0, faults["first_nonfinite_step"]
    assert faults["nonfinite_state_steps"] == 0
    assert faults["joint_limit_violations"] == 0
    assert faults["velocity_limit_violations"] == 0
    assert faults["solver_failures"] == 0
    assert faults["target_lost_steps"] == 0
    assert faults["status_counts"].get("fallback", 0) == 0


def test_soak_tracking_holds(report):
    tracking = report["tracking"]
    mean = tracking["center_error_px_mean_after_warmup"]
    worst = tracking["center_error_px_max_after_warmup"]
    assert tracking["undefined_center_steps_after_warmup"] == 0
    assert mean is not None and mean < MAX_MEAN_CENTER_PX, mean
    assert worst is not None and worst < MAX_CENTER_PX, worst
    assert tracking["center_error_px_steady"] < MAX_MEAN_CENTER_PX


def test_soak_memory_is_flat(report):
    memory = report["memory"]
    samples = dict(memory["rss_samples"])
    assert WARMUP_STEPS in samples and STEPS - 1 in samples
    growth = samples[STEPS - 1] - samples[WARMUP_STEPS]
    assert math.isfinite(growth)
    assert growth < MAX_RSS_GROWTH_MB, (growth, memory["rss_samples"])
