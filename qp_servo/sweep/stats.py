"""Statistics of a sweep's rows over seeds, with the definitions in one place.

- Interval of a mean: the 95 % bootstrap confidence interval by
  ``scipy.stats.bootstrap`` (BCa, :data:`N_RESAMPLES` resamples, seeded with
  :data:`BOOTSTRAP_SEED`, so the same rows give the same interval). Fewer than two
  values give no interval; identical values give the value itself as both bounds.
- **Success** of a run (:func:`is_success`): its ``outcome`` is ``success``
  (:mod:`qp_servo.runs.outcome`: the camera at its goal pose by the ground truth and
  the command still over the last second, after converging in the image without loss
  or limit crossing). :func:`is_converged` is the looser, image-only rate the tables
  give beside it: *converged*, ``settling_time_s`` not null (the image error at or
  below ``SETTLING_THRESHOLD_PX`` = 2 px from some time to the end of the run), with
  *no violation*: zero joint-limit and velocity-limit violation steps and zero
  target-lost steps (a row from before the strict success, without an
  ``outcome`` or a ``final_jitter_rad_s2``, is judged by this one for both). A rate
  k/n has the Wilson score interval
  (:func:`wilson_interval`, SciPy's).
- Controllers are compared on the same seeds: for each condition and seed present for
  both, the difference ``other - baseline`` (baseline: the sweep's first controller);
  its mean and the bootstrap interval of that mean (:func:`paired_differences`).
- Rows with an ``error`` (the run raised) are counted apart (``errors``) and left out
  of every statistic; a metric that is null or NaN in a run is left out of that
  metric's statistics only (``n`` is per metric).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from scipy.stats import binomtest, bootstrap

from ..metrics import RUN_KEYS
from ..runs.outcome import CONVERGED_OUTCOMES, OUTCOMES, SUCCESS

CONFIDENCE = 0.95
N_RESAMPLES = 2000
BOOTSTRAP_SEED = 0
#: Metrics whose zero count is required for a success.
VIOLATION_KEYS = ("joint_limit_violations", "velocity_limit_violations", "target_lost_steps")
#: Columns that describe a run rather than measure it: no statistics of these.
NOT_METRICS = frozenset({*RUN_KEYS, "steps", "host", "pid", "error", "cell_id", "cell_index"})


def wilson_interval(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The Wilson score interval of a proportion ``k / n`` (``(nan, nan)`` for n = 0):
    ``scipy.stats.binomtest(k, n).proportion_ci(method="wilson")``."""
    if n <= 0:
        return (math.nan, math.nan)
    if not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n (got k={k}, n={n})")
    ci = binomtest(k, n).proportion_ci(confidence_level=confidence, method="wilson")
    return (float(ci.low), float(ci.high))


def finite(values: Iterable[Any]) -> np.ndarray:
    """The finite numbers of ``values`` (None, NaN, inf, non-numbers dropped)."""
    out = []
    for v in values:
        if isinstance(v, bool):
            v = float(v)
        if isinstance(v, int | float | np.number) and math.isfinite(float(v)):
            out.append(float(v))
    return np.asarray(out, dtype=float)


def bootstrap_ci(
    values: Iterable[Any],
    confidence: float = CONFIDENCE,
    n_resamples: int = N_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
) -> tuple[float, float]:
    """The BCa bootstrap interval of the mean of ``values`` (finite ones only)."""
    x = finite(values)
    if x.size < 2:
        return (math.nan, math.nan)
    if np.ptp(x) == 0.0:
        return (float(x[0]), float(x[0]))
    for method in ("BCa", "percentile"):  # Degenerate BCa: fall back to percentile.
        res = bootstrap(
            (x,),
            np.mean,
            confidence_level=confidence,
            n_resamples=n_resamples,
            method=method,
            random_state=np.random.default_rng(seed),
        )
        low, high = float(res.confidence_interval.low), float(res.confidence_interval.high)
        if math.isfinite(low) and math.isfinite(high):
            break
    return (low, high)


def describe(values: Iterable[Any]) -> dict[str, Any]:
    """n, mean, median and the bootstrap interval of the mean (``ci_low``, ``ci_high``)."""
    x = finite(values)
    low, high = bootstrap_ci(x)
    return {
        "n": int(x.size),
        "mean": float(np.mean(x)) if x.size else None,
        "median": float(np.median(x)) if x.size else None,
        "ci_low": _num(low),
        "ci_high": _num(high),
    }


def is_converged(row: Mapping[str, Any]) -> bool:
    """Converged in the image (``settling_time_s`` not null) with no violation: the
    looser, image-only success (module docstring)."""
    if row.get("error"):
        return False
    outcome = row.get("outcome")
    if isinstance(outcome, str) and outcome:
        return outcome in CONVERGED_OUTCOMES
    settling = row.get("settling_time_s")
    if settling is None or (isinstance(settling, float) and math.isnan(settling)):
        return False
    return all((row.get(k) or 0) == 0 for k in VIOLATION_KEYS)


def is_success(row: Mapping[str, Any]) -> bool:
    """The run's outcome is ``success`` (module docstring). A row measured before the
    strict success (no ``final_jitter_rad_s2``: its ``success`` was the image's alone) is
    judged by :func:`is_converged`."""
    if row.get("error"):
        return False
    outcome = row.get("outcome")
    if isinstance(outcome, str) and outcome and "final_jitter_rad_s2" in row:
        return outcome == SUCCESS
    return is_converged(row)


def outcome_counts(rows: Sequence[Mapping[str, Any]]) -> dict[str, int]:
    """Runs per ``outcome`` (:mod:`qp_servo.runs.outcome`), in
    :data:`~qp_servo.runs.outcome.OUTCOMES` order, then any other value; rows without
    an outcome are not counted."""
    counts: dict[str, int] = {}
    for row in rows:
        value = row.get("outcome")
        if isinstance(value, str) and value:
            counts[value] = counts.get(value, 0) + 1
    order = {name: i for i, name in enumerate(OUTCOMES)}
    return dict(sorted(counts.items(), key=lambda kv: (order.get(kv[0], len(order)), kv[0])))


def success_rate(
    rows: Sequence[Mapping[str, Any]], judge: Callable[[Mapping[str, Any]], bool] = is_success
) -> dict[str, Any]:
    """k successes of n runs (by ``judge``: :func:`is_success`, or :func:`is_converged`
    for the image-only rate), the rate and its Wilson interval."""
    n = len(rows)
    k = sum(judge(r) for r in rows)
    low, high = wilson_interval(k, n)
    return {
        "k": k,
        "n": n,
        "rate": k / n if n else None,
        "ci_low": _num(low),
        "ci_high": _num(high),
    }


def metric_keys(rows: Sequence[Mapping[str, Any]], exclude: Iterable[str] = ()) -> list[str]:
    """Columns holding numbers in some row, minus descriptive ones and ``exclude``."""
    skip = set(NOT_METRICS) | set(exclude)
    keys: dict[str, None] = {}
    for row in rows:
        for key, value in row.items():
            if key in skip or key in keys:
                continue
            if isinstance(value, int | float) and not isinstance(value, bool):
                keys[key] = None
    return list(keys)


def paired_differences(
    baseline: Sequence[Mapping[str, Any]], other: Sequence[Mapping[str, Any]], key: str
) -> dict[str, Any]:
    """``other - baseline`` of ``key`` on the seeds both have finite values for."""
    a = {r["seed"]: r.get(key) for r in baseline}
    b = {r["seed"]: r.get(key) for r in other}
    diffs = []
    for seed in sorted(set(a) & set(b)):
        pair = finite([a[seed], b[seed]])
        if pair.size == 2:
            diffs.append(pair[1] - pair[0])
    out = describe(diffs)
    return out


def _num(x: float) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


#: Metrics of the markdown tables (summary.json has every numeric metric), with labels.
#: "Steady": over the run's second half (:mod:`qp_servo.metrics`), as `compare`'s table.
MAIN_METRICS = {
    "center_error_px_steady": "steady centre error (px)",
    "depth_error_m_steady": "steady depth error (m)",
    "mae_px_steady": "steady MAE of own descriptor (px)",
    "jitter_rad_s2_steady": "steady jitter (rad/s²)",
    "final_jitter_rad_s2": "jitter over the last second (rad/s²)",
    "settling_time_s": "settling time (s)",
    "final_translation_error_mm": "final translation error from the goal (mm)",
    "final_rotation_error_deg": "final rotation error from the goal (deg)",
    "joint_travel_rad": "joint travel (rad)",
}
