"""The simulated-arm driver in wall-clock time on the Puma: the reference circle gives
the simulated loop's metrics within 15 %.

The simulated loop renders, decides and steps the physics in lock-step; here the arm
runs on the wall clock while the loop renders, detects and solves, so each command
reaches the arm a frame-to-command latency later than in simulation (and periods may
be late). The QP's world-frame filter predicts the target to the command's time, which
absorbs most of it: over 30 runs of ``qp`` on an idle 2-core machine (latency p50 8-11
ms of the 20 ms period) the live steady centre error was 4-10 % above the simulated
loop's (0.426-0.449 px against 0.408), and 10.6 % once in CI, after the slow tests;
the tolerance is that spread's, with room. Slow (20 s of wall time per controller):
CI's second step.
"""

from __future__ import annotations

import pytest
from live_parts import build_loop

from qp_servo.live.clock import WallClock
from qp_servo.live.simulated_driver import SimulatedDriver
from qp_servo.runs.episode import run_episode
from qp_servo.scenario import load_scenario
from qp_servo.scene import load_scene

#: The metrics compared (relative difference <= :data:`TOLERANCE`) and those that must be
#: equal.
COMPARED = ("mae_px_steady", "center_error_px_steady", "depth_error_m_steady", "jitter_rad_s2")
EQUAL = ("joint_limit_violations", "velocity_limit_violations", "target_lost_steps")
#: A run that skipped more than this share of its periods (no command at all in them:
#: the client did not get a core in time) measured the machine, not the loop.
MAX_SKIPPED = 0.05
#: The relative difference allowed (module docstring: the measured spread).
TOLERANCE = 0.15


@pytest.mark.slow
@pytest.mark.realtime
@pytest.mark.parametrize("controller", ["qp", "paper-a"])
def test_the_wall_clock_simulated_arm_matches_the_simulated_loop(controller):
    scene = load_scene("sphere_tracking")
    scenario = load_scenario("circle")
    clock = WallClock()
    driver = SimulatedDriver(scene, clock=clock)
    loop, eye = build_loop(scene, driver, clock, scenario=scenario, controller=controller)
    try:
        live = loop.run().metrics
    finally:
        eye.close()
        driver.close()
    planned = round(scenario.duration_s * scenario.rate_hz)
    if live["skipped_periods"] > MAX_SKIPPED * planned:
        pytest.skip(
            f"the loop skipped {live['skipped_periods']} of {planned} periods (over "
            f"{MAX_SKIPPED:.0%}): the machine is too loaded to keep a {scenario.rate_hz:g} Hz loop"
        )
    simulated = run_episode(controller, scenario).metrics
    report = {k: live[k] for k in ("late_periods", "latency_ms_p50", "latency_ms_p99")}
    report |= {k: (live[k], simulated[k]) for k in COMPARED + EQUAL}
    for key in COMPARED:
        assert live[key] == pytest.approx(simulated[key], rel=TOLERANCE), report
    for key in EQUAL:
        assert live[key] == simulated[key], report
