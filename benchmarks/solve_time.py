"""QP solve time, accuracy and bound violations per backend, on a real episode.

What it does:

1. Runs one closed-loop episode of preset ``qp`` on the reference scenario
   (``circle``) and captures, at every control step, the Observation given to the
   law and every QP the law built (the law is given a backend that keeps a copy of
   each problem it solves, so the captured problems are exactly the law's, in episode
   order).
2. Solves every captured problem with every installed qpsolvers backend (their
   qpsolvers defaults, as :class:`~qp_servo.laws.qp.law.QPLaw` calls them) and
   with ``osqp-persistent`` (one warm-started :class:`OsqpPersistentBackend` problem per
   limit set, fed the problems in episode order, as the law uses it).
3. Reference solution: ``quadprog`` (Goldfarb-Idnani dual active set: exact up to
   round-off on these strictly convex QPs), cross-checked against ProxQP and
   Clarabel at tolerances of 1e-12.
4. Replays the captured Observations through a fresh ``qp`` law to time the QP
   assembly (``QPLaw.build_problem``: mink.build_ik's problem, assembled by
   :mod:`qp_servo.laws.qp.problem`) of each step; the "step" time of a backend is
   assembly + solve of the same problem.
5. Replays the Observations through fresh ``pinv`` and ``resolved_rates`` laws
   (sphere descriptor), the ``qp`` law and the ``qp`` law with each backend
   (``compute_us_median``), timing ``compute()``.
6. Stress sets: on the reference episode no limit is active at the optimum, so
   bound violations are all zero there. Extra episodes of preset ``qp`` where limits
   bind (``--stress``, default ``joint_limit`` (the joint limit binds) and
   ``circle:90`` (gain 90/s, lambda T = 1.8: the velocity and acceleration limits
   bind; 100/s is refused, lambda T = 2)) are
   captured and solved the same way (``stress`` in the JSON, one entry per set).
   Problems the reference finds infeasible (the law then relaxes) are left out of
   the accuracy statistics.

Timing statistics: median and p99 over all repeats and problems; ``*_best_median``
is the median over problems of the fastest repeat, robust to load from other
processes. Backends (and laws) take turns, one pass each per round.

Units: times in microseconds; ``max_abs_dqdot_error`` in rad/s;
``max_bound_violation`` is ``max(G x - h, 0) / T``: rad/s for the joint limit rows
(configuration, velocity, acceleration), px/s for the visibility rows (the
breakdown per limit is in ``bound_violation_by_limit``).

Usage::

    python benchmarks/solve_time.py                 # full 20 s episode, 5 repeats
    python benchmarks/solve_time.py --quick         # 1 repeat, 2 s stress episodes
    python benchmarks/solve_time.py --quick --duration 0.3 --no-stress   # smoke test
    python benchmarks/solve_time.py --json out.json --profile 25
"""

from __future__ import annotations

import argparse
import contextlib
import cProfile
import gc
import io
import math
import os
import platform
import pstats
import sys
import time
import warnings
from dataclasses import dataclass

import numpy as np
import qpsolvers
from machine import code_state, machine_info, package_versions, write_json

from qp_servo.laws.presets import make_factory
from qp_servo.laws.qp.backends import PERSISTENT_OSQP, make_backend
from qp_servo.laws.qp.backends.osqp_persistent_backend import OsqpPersistentBackend
from qp_servo.loop.simulated_loop import SimulatedLoop
from qp_servo.scenario import load_scenario

REFERENCE = "quadprog"
#: Stress episodes (scenario[:gain]) whose limits bind at the optimum.
DEFAULT_STRESS = ("joint_limit", "circle:90")
#: Tight settings of the cross-check solvers.
CROSS_CHECK = {
    "proxqp": {"eps_abs": 1e-12, "eps_rel": 0.0},
    "clarabel": {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12},
}
#: Laws replayed on the captured observations: (key, preset, options).
LAWS = (
    ("pinv", "pinv", {"descriptor": "sphere"}),
    ("resolved_rates", "resolved_rates", {"descriptor": "sphere"}),
    ("qp", "qp", {}),
    ("qp-image", "qp-image", {}),  # The image-space filter: the world estimator's cost.
)
PACKAGES = (
    "numpy",
    "scipy",
    "mujoco",
    "mink",
    "qpsolvers",
    "osqp",
    "daqp",
    "quadprog",
    "proxsuite",
    "clarabel",
    "opencv-python-headless",
)


@dataclass
class Captured:
    """One QP the law built: step, limit-set index, problem, rows of each limit."""

    step: int
    index: int
    problem: qpsolvers.Problem
    rows: list[tuple[str, int, int]]  # (limit class, first row, end row)


# --------------------------------------------------------------------------- machine


def _machine_info() -> dict:
    """CPU, OS, Python and package versions."""
    blas = None
    with contextlib.suppress(Exception):
        blas = np.show_config(mode="dicts")["Build Dependencies"]["blas"]["name"]
    return machine_info(
        implementation=platform.python_implementation(),
        blas=blas,
        omp_num_threads=os.environ.get("OMP_NUM_THREADS"),
        versions=package_versions(PACKAGES),
        code=code_state(),
    )


# --------------------------------------------------------------------------- capture


def fresh_law(loop, preset: str = "qp", **options):
    """A new law of ``preset`` for the loop's robot, camera, target and period."""
    kinematics = loop.scene.kinematics(loop.scenario.kinematic)
    return make_factory(preset, **options)(kinematics, loop.intrinsics, loop.target, loop.period)


class CapturingBackend:
    """The law's QP backend (DAQP) that also keeps a copy of every problem: passed to
    the law as its ``solver`` (a seam, no patching). ``step`` and ``index`` locate
    each problem: the observer :meth:`end_step` advances the step after the law ran,
    and ``index`` counts the solves within a step (0: all limits; 1: relaxed)."""

    def __init__(self) -> None:
        self.inner = make_backend("daqp")
        self.law = None
        self.problems: list[Captured] = []
        self.step = 0
        self.index = 0

    def solve(self, problem):
        parts = self.law.parts
        rows = _limit_rows(parts.configuration, parts.limit_sets[self.index], self.law.period)
        self.problems.append(Captured(self.step, self.index, _copy(problem), rows))
        self.index += 1
        return self.inner.solve(problem)

    def end_step(self) -> None:
        self.step += 1
        self.index = 0


class AssemblyTimer:
    """A backend that times the law's QP assembly (``law.build_problem``, i.e.
    mink.build_ik's problem) ``repeats`` times per solve, then solves with DAQP."""

    def __init__(self, repeats: int) -> None:
        self.inner = make_backend("daqp")
        self.repeats = repeats
        self.law = None
        self.index = 0
        self.built: list[tuple[float, qpsolvers.Problem]] = []

    def solve(self, problem):
        samples = []
        for _ in range(self.repeats):
            t0 = time.perf_counter_ns()
            self.law.build_problem(self.index)
            samples.append((time.perf_counter_ns() - t0) / 1000.0)
        self.built.append((float(np.median(samples)), problem))
        self.index += 1
        return self.inner.solve(problem)


def _limit_rows(configuration, limits, dt) -> list[tuple[str, int, int]]:
    rows, start = [], 0
    for limit in limits or ():
        constraint = limit.compute_qp_inequalities(configuration, dt)
        if constraint.inactive:
            continue
        n = len(constraint.h)
        rows.append((type(limit).__name__, start, start + n))
        start += n
    return rows


def _copy(problem: qpsolvers.Problem) -> qpsolvers.Problem:
    def c(a):
        return None if a is None else np.array(a, dtype=float, copy=True)

    return qpsolvers.Problem(
        c(problem.P), c(problem.q), c(problem.G), c(problem.h), c(problem.A), c(problem.b)
    )


def capture_episode(scenario, **options) -> tuple[SimulatedLoop, list, list[Captured], dict]:
    """Run preset ``qp`` (law ``options``) on ``scenario``: observations and QPs built."""
    backend = CapturingBackend()
    loop = SimulatedLoop(scenario, make_factory("qp", backend=backend, **options))
    backend.law = loop.law
    observations: list = []
    statuses: dict[str, int] = {}

    def observe(record) -> None:
        observations.append(record.observation)
        status = str(record.solver_status)
        statuses[status] = statuses.get(status, 0) + 1
        backend.end_step()

    try:
        result = loop.run(observers=[observe])
    finally:
        loop.close()
    return loop, observations, backend.problems, {"statuses": statuses, "metrics": result.metrics}


# --------------------------------------------------------------------------- solving


def _solve(problem, solver, **settings) -> tuple[np.ndarray | None, float]:
    """(x or None, solve time in us) with ``qpsolvers.solve_problem``."""
    t0 = time.perf_counter_ns()
    try:
        solution = qpsolvers.solve_problem(problem, solver=solver, **settings)
        x = solution.x if solution.found else None
    except Exception:
        x = None
    us = (time.perf_counter_ns() - t0) / 1000.0
    if x is not None and not np.all(np.isfinite(x)):
        x = None
    return x, us


def solve_pass(captured: list[Captured], solver: str):
    """One pass over the problems in episode order: solutions and solve times (us).

    ``osqp-persistent`` uses one fresh :class:`OsqpPersistentBackend` per limit set for the
    pass (set up on its first problem, then updated and warm-started), as the law.
    """
    times = np.empty(len(captured))
    solutions: list[np.ndarray | None] = [None] * len(captured)
    gc.collect()
    if solver == PERSISTENT_OSQP:
        persistent: dict[int, OsqpPersistentBackend] = {}
        for i, item in enumerate(captured):
            osqp_problem = persistent.setdefault(item.index, OsqpPersistentBackend())
            t0 = time.perf_counter_ns()
            try:
                x = osqp_problem.solve(item.problem)
            except Exception:
                x = None
            times[i] = (time.perf_counter_ns() - t0) / 1000.0
            if x is not None and not np.all(np.isfinite(x)):
                x = None
            solutions[i] = x
    else:
        for i, item in enumerate(captured):
            solutions[i], times[i] = _solve(item.problem, solver)
    return solutions, times


def violations(item: Captured, x: np.ndarray, period: float) -> dict[str, float]:
    """max(G x - h, 0) / T per limit class."""
    p = item.problem
    if p.G is None:
        return {}
    excess = np.maximum(p.G @ x - p.h, 0.0) / period
    out: dict[str, float] = {}
    for name, a, b in item.rows:
        if b > a:
            out[name] = max(out.get(name, 0.0), float(np.max(excess[a:b])))
    return out


def accuracy(captured, solutions, reference, period) -> dict:
    """Max |qdot - qdot_ref|, worst bound violations and failures of one backend.

    Problems the reference finds infeasible are left out of the error and violation
    statistics; ``solved_infeasible`` counts those for which the backend still
    returned a solution. ``failures`` counts feasible problems it did not solve.
    """
    error = 0.0
    worst: dict[str, float] = {}
    failures = solved_infeasible = 0
    for item, x, x_ref in zip(captured, solutions, reference, strict=True):
        if x_ref is None:
            solved_infeasible += x is not None
            continue
        if x is None:
            failures += 1
            continue
        error = max(error, float(np.max(np.abs(x - x_ref))) / period)
        for name, v in violations(item, x, period).items():
            worst[name] = max(worst.get(name, 0.0), v)
    return {
        "max_abs_dqdot_error": error,
        "max_bound_violation": max(worst.values(), default=0.0),
        "bound_violation_by_limit": worst,
        "failures": failures,
        "solved_infeasible": solved_infeasible,
    }


# --------------------------------------------------------------------------- replay


def replay_assembly(loop, observations, captured, repeats: int):
    """Per captured problem: median assembly time (us) in a fresh ``qp`` law.

    Also checks that the replayed problems equal the captured ones (the law is
    deterministic given its observations).
    """
    timer = AssemblyTimer(repeats)
    law = fresh_law(loop, "qp", backend=timer)
    timer.law = law
    law.reset()
    gc.collect()
    for observation in observations:
        timer.index = 0
        law.compute(observation)
    built = timer.built
    matches = len(built) == len(captured)
    deviation = 0.0
    if matches:
        for (_, p), item in zip(built, captured, strict=True):
            c = item.problem
            if p.G.shape != c.G.shape:
                matches = False
                break
            for a, b in ((p.P, c.P), (p.q, c.q), (p.G, c.G), (p.h, c.h)):
                deviation = max(deviation, float(np.max(np.abs(np.asarray(a) - b))))
    times = np.array([t for t, _ in built]) if matches else np.full(len(captured), np.nan)
    return times, {"replay_matches_capture": bool(matches), "replay_max_deviation": deviation}


def time_laws(loop, observations, specs: dict, repeats: int) -> dict[str, np.ndarray]:
    """compute() times (repeats x steps) of fresh laws replaying the observations.

    ``specs`` maps a key to (preset, options). The laws take turns, one replay each
    per round, so that a burst of machine load does not hit one law only.
    """
    laws = {key: fresh_law(loop, preset, **options) for key, (preset, options) in specs.items()}
    times = {key: np.empty((repeats, len(observations))) for key in laws}
    for r in range(repeats):
        for key, law in laws.items():
            law.reset()
            gc.collect()
            row = times[key][r]
            for i, observation in enumerate(observations):
                t0 = time.perf_counter_ns()
                law.compute(observation)
                row[i] = (time.perf_counter_ns() - t0) / 1000.0
    return times


def best_median(times: np.ndarray) -> float:
    """Median over problems (steps) of the fastest repeat: robust to machine load."""
    return float(np.median(np.min(times, axis=0)))


def profile_qp(loop, observations, top: int) -> str:
    """cProfile of a fresh ``qp`` law replaying the observations (top by tottime)."""
    law = fresh_law(loop)
    law.reset()
    profiler = cProfile.Profile()
    profiler.enable()
    for observation in observations:
        law.compute(observation)
    profiler.disable()
    out = io.StringIO()
    stats = pstats.Stats(profiler, stream=out)
    stats.sort_stats("tottime").print_stats(top)
    stats.sort_stats("cumulative").print_stats(top)
    return out.getvalue()


# --------------------------------------------------------------------------- main


def solver_names() -> list[str]:
    names = list(qpsolvers.available_solvers)
    if "osqp" in names:
        names.append(PERSISTENT_OSQP)
    return names


def cross_check_reference(captured, reference, period) -> dict:
    """Max |qdot_ref - qdot| of tightly-set ProxQP and Clarabel against the reference."""
    out = {}
    for name, settings in CROSS_CHECK.items():
        if name not in qpsolvers.available_solvers:
            continue
        worst, failed = 0.0, 0
        for item, x_ref in zip(captured, reference, strict=True):
            x, _ = _solve(item.problem, name, **settings)
            if x is None or x_ref is None:
                failed += 1
                continue
            worst = max(worst, float(np.max(np.abs(x - x_ref))) / period)
        out[name] = {"settings": settings, "max_abs_dqdot_diff": worst, "failures": failed}
    return out


def active_steps(captured, reference) -> dict[str, int]:
    """Per limit: number of problems where the reference solution touches it."""
    counts: dict[str, int] = {}
    for item, x in zip(captured, reference, strict=True):
        if x is None or item.problem.G is None:
            continue
        slack = item.problem.G @ x - item.problem.h
        for name, a, b in item.rows:
            counts[name] = counts.get(name, 0) + int(np.any(slack[a:b] > -1e-9))
    return counts


def solve_set(captured, period, repeats, assembly_us=None) -> tuple[dict, dict]:
    """Every backend on a captured problem set: timings and accuracy; reference info."""
    reference, _ = solve_pass(captured, REFERENCE)
    info = {
        "solver": REFERENCE,
        "infeasible": sum(x is None for x in reference),
        "cross_check": cross_check_reference(captured, reference, period),
        "active_steps": active_steps(captured, reference),
    }
    names = solver_names()
    times = {name: np.empty((repeats, len(captured))) for name in names}
    solutions = {}
    for r in range(repeats):  # Backends take turns (machine load spreads evenly).
        for name in names:
            solutions[name], times[name][r] = solve_pass(captured, name)
    results = {}
    for name in names:
        t = times[name]
        entry = {
            "solve_us_median": float(np.median(t)),
            "solve_us_p99": float(np.percentile(t, 99)),
            "solve_us_best_median": best_median(t),
        }
        if assembly_us is not None:
            entry["step_us_median"] = float(np.median(assembly_us + np.median(t, axis=0)))
        entry |= accuracy(captured, solutions[name], reference, period)
        results[name] = entry
    return results, info


def run(
    duration_s: float | None,
    repeats: int,
    law_repeats: int,
    scenario_name: str,
    stress_specs: list[str],
    stress_duration_s: float | None = None,
) -> dict:
    if REFERENCE not in qpsolvers.available_solvers:
        raise SystemExit(f"reference solver {REFERENCE} is not installed")
    scenario = load_scenario(scenario_name).with_overrides(duration_s=duration_s)
    machine = _machine_info()  # Before the run: the load average is the other processes'.
    t_start = time.perf_counter()
    loop, observations, captured, episode = capture_episode(scenario)
    if not captured:
        raise SystemExit("the episode built no QP (target never seen?)")
    period = loop.period

    assembly_us, replay = replay_assembly(loop, observations, captured, repeats)
    results, reference = solve_set(captured, period, repeats, assembly_us)

    specs = {key: (preset, options) for key, preset, options in LAWS}
    specs |= {f"qp[{name}]": ("qp", {"solver": name}) for name in results}
    times = time_laws(loop, observations, specs, law_repeats)
    for name in results:
        results[name]["compute_us_median"] = float(np.median(times[f"qp[{name}]"]))
    laws = {
        key: {
            "step_us_median": float(np.median(times[key])),
            "step_us_p99": float(np.percentile(times[key], 99)),
            "step_us_best_median": best_median(times[key]),
        }
        for key, _, _ in LAWS
    }
    ratio = laws["qp"]["step_us_median"] / laws["pinv"]["step_us_median"]
    ratio_best = laws["qp"]["step_us_best_median"] / laws["pinv"]["step_us_best_median"]

    stress = {}
    for spec in stress_specs:
        name, _, gain_text = spec.partition(":")
        options = {"gain": float(gain_text)} if gain_text else {}
        try:
            stress_scenario = load_scenario(name).with_overrides(duration_s=stress_duration_s)
        except Exception as exc:  # e.g. a scenario that is not shipped (any more).
            stress[spec] = {"description": f"skipped: {exc}", "solvers": {}}
            continue
        stress_loop, _, stress_captured, stress_episode = capture_episode(
            stress_scenario, **options
        )
        stress_results, stress_reference = solve_set(stress_captured, stress_loop.period, repeats)
        gain = f"gain {options['gain']:g}/s" if options else "its preset gain"
        stress[spec] = {
            "description": f"preset qp on `{name}` with {gain}",
            "scenario": name,
            "gain": options.get("gain"),
            "problems": len(stress_captured),
            "statuses": stress_episode["statuses"],
            "reference": stress_reference,
            "solvers": stress_results,
        }

    default_solver = fresh_law(loop).solver
    return {
        "solvers": results,
        "laws": laws,
        "qp_over_pinv_step_ratio": ratio,
        "qp_over_pinv_step_ratio_best": ratio_best,
        "assembly_us_median": float(np.median(assembly_us)),
        "reference": reference,
        "stress": stress,
        "episode": {
            "scenario": scenario.name,
            "duration_s": scenario.duration_s,
            "steps": len(observations),
            "problems": len(captured),
            "problem_size": [int(captured[0].problem.P.shape[0]), int(len(captured[0].problem.h))],
            "statuses": episode["statuses"],
            "qp_default_solver": default_solver,
            "repeats": repeats,
            "law_repeats": law_repeats,
            **replay,
        },
        "wall_s": time.perf_counter() - t_start,
        "machine": machine,
        "_loop": loop,
        "_observations": observations,
    }


def _fmt(x: float, digits: int = 1) -> str:
    if x is None or not math.isfinite(x):
        return "n/a"
    return f"{x:.{digits}f}"


def _sci(x: float) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{x:.1e}"


def markdown(report: dict) -> str:
    ep, m = report["episode"], report["machine"]
    lines = [
        f"QP solve benchmark: scenario `{ep['scenario']}`, {ep['steps']} steps, "
        f"{ep['problems']} QPs ({ep['problem_size'][0]} variables, "
        f"{ep['problem_size'][1]} inequalities), {ep['repeats']} repeats; "
        f"reference {report['reference']['solver']}.",
        f"Machine: {m['cpu']} ({m['logical_cpus']} CPUs), Python {m['python']}, "
        f"BLAS {m['blas']}, load average {_load(m)}; code {_code(m)}.",
        "Times: median and p99 over all repeats; best = median over problems of the "
        "fastest repeat (robust to load from other processes).",
        "",
        "| solver | solve median (µs) | solve p99 (µs) | solve best (µs) "
        "| build+solve median (µs) | compute() median (µs) | max abs dqdot err (rad/s) "
        "| max bound violation (/s) | failures |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, r in report["solvers"].items():
        lines.append(
            f"| {name} | {_fmt(r['solve_us_median'])} | {_fmt(r['solve_us_p99'])} "
            f"| {_fmt(r['solve_us_best_median'])} "
            f"| {_fmt(r['step_us_median'])} | {_fmt(r['compute_us_median'])} "
            f"| {_sci(r['max_abs_dqdot_error'])} | {_sci(r['max_bound_violation'])} "
            f"| {r['failures']} |"
        )
    lines += [
        "",
        f"Assembly (law.build_problem) median: {_fmt(report['assembly_us_median'])} µs "
        f"(replay matches capture: {ep['replay_matches_capture']}).",
        "Cross-check of the reference: "
        + ", ".join(
            f"{k} {_sci(v['max_abs_dqdot_diff'])} rad/s"
            for k, v in report["reference"]["cross_check"].items()
        ),
        "",
        "| law | compute() median (µs) | p99 (µs) | best (µs) |",
        "|---|---:|---:|---:|",
    ]
    for name, r in report["laws"].items():
        lines.append(
            f"| {name} | {_fmt(r['step_us_median'])} | {_fmt(r['step_us_p99'])} "
            f"| {_fmt(r['step_us_best_median'])} |"
        )
    lines += [
        "",
        f"qp / pinv step ratio: {report['qp_over_pinv_step_ratio']:.2f} "
        f"(best-of-repeats: {report['qp_over_pinv_step_ratio_best']:.2f}) "
        f"(qp law default solver: {ep['qp_default_solver']}).",
        "Limits active at the reference solution (steps): "
        + _active(report["reference"]["active_steps"]),
    ]
    for stress in (report.get("stress") or {}).values():
        if not stress.get("solvers"):
            lines += ["", f"Stress set {stress['description']}."]
            continue
        ref = stress["reference"]
        lines += [
            "",
            f"Stress set: {stress['description']}; {stress['problems']} QPs "
            f"({ref['infeasible']} infeasible, statuses {stress['statuses']}); limits active "
            f"(steps): {_active(ref['active_steps'])}; reference cross-check: "
            + ", ".join(
                f"{k} {_sci(v['max_abs_dqdot_diff'])} rad/s" for k, v in ref["cross_check"].items()
            ),
            "",
            "| solver | solve median (µs) | solve p99 (µs) | max abs dqdot err (rad/s) "
            "| max bound violation (/s) | worst limit | failures | solved infeasible |",
            "|---|---:|---:|---:|---:|---|---:|---:|",
        ]
        for name, r in stress["solvers"].items():
            by = r["bound_violation_by_limit"]
            worst = max(by, key=by.get) if by and max(by.values()) > 0.0 else "-"
            lines.append(
                f"| {name} | {_fmt(r['solve_us_median'])} | {_fmt(r['solve_us_p99'])} "
                f"| {_sci(r['max_abs_dqdot_error'])} | {_sci(r['max_bound_violation'])} "
                f"| {worst} | {r['failures']} | {r['solved_infeasible']} |"
            )
    return "\n".join(lines)


def _load(machine: dict) -> str:
    load = machine.get("load_average")
    return "n/a" if not load else " ".join(f"{x:.2f}" for x in load)


def _code(machine: dict) -> str:
    code = machine.get("code") or {}
    commit = (code.get("commit") or "unknown")[:10]
    modified = code.get("modified")
    return commit if not modified else f"{commit} + modified {', '.join(modified)}"


def _active(counts: dict[str, int]) -> str:
    return ", ".join(f"{k.removesuffix('Limit')} {v}" for k, v in counts.items()) or "none"


class _NullWriter(io.TextIOBase):
    """Swallows the OSQP polishing messages (printed even with verbose=False)."""

    def write(self, text: str) -> int:
        return len(text)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Times in µs; dqdot errors and bound violations per second (see module doc).",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="1 solve pass and 2 law replays of the same full episode, 2 s stress episodes",
    )
    parser.add_argument("--duration", type=float, default=None, help="episode length in s")
    parser.add_argument("--repeats", type=int, default=None, help="solve passes per backend")
    parser.add_argument("--law-repeats", type=int, default=None, help="replays per law")
    parser.add_argument("--scenario", default="circle", help="scenario name (default circle)")
    parser.add_argument("--json", metavar="PATH", help="write the results as JSON")
    parser.add_argument(
        "--stress",
        action="append",
        metavar="SCENARIO[:GAIN]",
        help=f"extra episode whose limits bind, repeatable (default: {' '.join(DEFAULT_STRESS)})",
    )
    parser.add_argument("--no-stress", action="store_true", help="skip the stress sets")
    parser.add_argument(
        "--profile", type=int, metavar="N", default=0, help="print a cProfile of the qp law (top N)"
    )
    args = parser.parse_args(argv)
    # --quick keeps the reference episode whole: its first 2 s are the transient, whose
    # steps cost more than the steady tracking's, so a 2 s episode gives another
    # qp / pinv ratio. Only the stress episodes are cut.
    duration = args.duration
    stress_duration = duration if duration is not None else (2.0 if args.quick else None)
    repeats = args.repeats if args.repeats is not None else (1 if args.quick else 5)
    law_repeats = args.law_repeats if args.law_repeats is not None else (2 if args.quick else 5)
    if duration is not None and not duration > 0.0:
        parser.error("--duration must be > 0")
    if repeats < 1 or law_repeats < 1:
        parser.error("--repeats and --law-repeats must be >= 1")

    stress_specs = [] if args.no_stress else (args.stress or list(DEFAULT_STRESS))
    with warnings.catch_warnings(), contextlib.redirect_stdout(_NullWriter()):
        # qpsolvers converts dense P, G to CSC for clarabel and osqp (timed, as in the law).
        warnings.filterwarnings("ignore", message="Converted matrix")
        # Clarabel's "AlmostSolved" notes: the accuracy columns measure what they mean.
        warnings.filterwarnings("ignore", message="Clarabel.rs terminated with status")
        warnings.filterwarnings("ignore", message="OSQP exited with status")
        report = run(duration, repeats, law_repeats, args.scenario, stress_specs, stress_duration)
    loop, observations = report.pop("_loop"), report.pop("_observations")
    print(markdown(report))
    if args.profile:
        print()
        print(profile_qp(loop, observations, args.profile))
    if args.json:
        write_json(args.json, report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
