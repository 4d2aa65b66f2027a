"""Sweep statistics against known values."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as sps

from qp_servo.sweep import stats
from qp_servo.sweep.report import summarise_rows


def test_wilson_matches_hand_computed_value():
    # 8 of 10, z = 1.959964: centre (0.8 + z^2/20) / (1 + z^2/10) = 0.716740,
    # half-width z / (1 + z^2/10) * sqrt(0.8 * 0.2 / 10 + z^2 / 400) = 0.226578,
    # so 0.716740 -+ 0.226578.
    low, high = stats.wilson_interval(8, 10)
    assert low == pytest.approx(0.490162, abs=1e-6)
    assert high == pytest.approx(0.943318, abs=1e-6)
    ref = sps.binomtest(8, 10).proportion_ci(method="wilson")
    assert (low, high) == pytest.approx((ref.low, ref.high), abs=1e-12)


def test_wilson_edges():
    low, high = stats.wilson_interval(0, 5)
    assert low == 0.0 and high == pytest.approx(0.434482, abs=1e-6)
    assert stats.wilson_interval(5, 5)[1] == 1.0
    assert all(math.isnan(x) for x in stats.wilson_interval(0, 0))


def test_bootstrap_is_seeded_bca_of_the_mean():
    x = np.random.default_rng(42).normal(10.0, 2.0, size=30)
    ci = stats.bootstrap_ci(x)
    assert ci == stats.bootstrap_ci(list(x))  # Same rows, same interval.
    ref = sps.bootstrap(
        (x,),
        np.mean,
        confidence_level=0.95,
        n_resamples=stats.N_RESAMPLES,
        method="BCa",
        random_state=np.random.default_rng(stats.BOOTSTRAP_SEED),
    ).confidence_interval
    assert ci == pytest.approx((ref.low, ref.high), rel=1e-12)
    # Close to the t interval of a normal sample's mean.
    t = sps.t.interval(0.95, len(x) - 1, loc=x.mean(), scale=sps.sem(x))
    assert ci[0] < x.mean() < ci[1]
    assert ci == pytest.approx(t, abs=0.25)


def test_bootstrap_edges():
    assert all(math.isnan(v) for v in stats.bootstrap_ci([1.0]))
    assert stats.bootstrap_ci([2.0, 2.0, None, float("nan")]) == (2.0, 2.0)


def _row(controller, seed, settle=1.0, joint=0, lost=0, err="", centre=1.0):
    return {
        "controller": controller,
        "scenario": "circle",
        "seed": seed,
        "pixel_noise_px": 0.5,
        "settling_time_s": settle,
        "joint_limit_violations": joint,
        "velocity_limit_violations": 0,
        "target_lost_steps": lost,
        "center_error_px_steady": centre,
        "error": err,
    }


def test_success_definition():
    assert stats.is_success(_row("a", 0))
    assert not stats.is_success(_row("a", 0, settle=None))
    assert not stats.is_success(_row("a", 0, joint=3))
    assert not stats.is_success(_row("a", 0, lost=1))
    assert not stats.is_success(_row("a", 0, err="boom"))


def test_summary_pairs_on_seeds_and_skips_errors():
    rows = [_row("a", s, centre=float(s)) for s in range(5)]
    rows += [_row("b", s, centre=float(s) + 2.0) for s in range(4)]  # Seed 4 missing.
    rows += [_row("b", 4, err="RuntimeError: x")]
    rows[0]["settling_time_s"] = None
    s = summarise_rows(rows, ["a", "b"], ["pixel_noise_px"])
    (cond,) = s["conditions"]
    assert cond["condition"] == {"scenario": "circle", "pixel_noise_px": 0.5}
    a, b = cond["controllers"]["a"], cond["controllers"]["b"]
    assert a["success"]["k"] == 4 and a["success"]["n"] == 5
    assert b["errors"] == 1 and b["success"]["n"] == 4
    assert a["metrics"]["center_error_px_steady"]["mean"] == pytest.approx(2.0)
    assert a["metrics"]["center_error_px_steady"]["median"] == pytest.approx(2.0)
    diff = cond["paired"]["b - a"]["center_error_px_steady"]
    assert diff["n"] == 4  # The seeds both have.
    assert (diff["mean"], diff["ci_low"], diff["ci_high"]) == (2.0, 2.0, 2.0)
    assert "pixel_noise_px" not in s["metrics"] and "seed" not in s["metrics"]


def test_summary_conditions_follow_the_grid_values_not_the_finish_order():
    rows = []
    for noise in (2.0, 0.0, 10.0, 0.5):  # The order runs happened to finish in.
        row = _row("a", 0)
        row["pixel_noise_px"] = noise
        rows.append(row)
    s = summarise_rows(rows, ["a"], ["pixel_noise_px"])
    assert [c["condition"]["pixel_noise_px"] for c in s["conditions"]] == [0.0, 0.5, 2.0, 10.0]


def test_seeds_that_cannot_differ_are_said_so_and_plots_use_the_palette(tmp_path):
    """A noise-free scenario gives every seed the same value: the summary says so
    instead of an interval [27.1, 27.1]; the plots colour each controller as the
    comparisons do, and a metric spanning decades gets a log axis."""
    import matplotlib.colors

    from qp_servo.palette import controller_colors, hex_color
    from qp_servo.sweep.plots import plot_summary, summary_figures
    from qp_servo.sweep.report import markdown

    rows = []
    for noise, centre in ((0.0, 0.3), (1.0, 30.0), (2.0, 300.0)):
        for seed in range(3):
            for name, factor in (("qp", 1.0), ("paper-a", 2.0)):
                row = _row(name, seed, centre=centre * factor)
                row["pixel_noise_px"] = noise
                rows.append(row)
    s = summarise_rows(rows, ["qp", "paper-a"], ["pixel_noise_px"])
    s["spec"] = {"grid": {"pixel_noise_px": [0.0, 1.0, 2.0]}}  # As summarise() adds it.
    text = markdown(s)
    assert "(all 3 seeds alike)" in text and "[0.3, 0.3]" not in text
    paths = plot_summary(s, tmp_path)
    assert paths and all(p.is_file() and p.stat().st_size > 1000 for p in paths)
    figures = dict(summary_figures(s))
    (ax,) = figures["center_error_px_steady__vs__pixel_noise_px.png"].axes
    colors = {line.get_label(): matplotlib.colors.to_hex(line.get_color()) for line in ax.lines}
    palette = controller_colors(["qp", "paper-a"])
    assert colors == {n: hex_color(c) for n, c in palette.items()}
    assert ax.get_yscale() == "log"  # 0.3 to 600 px: three decades.
    (success,) = figures["success__vs__pixel_noise_px.png"].axes
    assert success.get_yscale() == "linear"


def test_outcome_counts_in_the_outcomes_order():
    from qp_servo.sweep.stats import outcome_counts

    rows = [{"outcome": "stalled"}, {"outcome": "success"}, {"outcome": "stalled"}, {}]
    rows.append({"outcome": "lost: out of view"})
    counts = outcome_counts(rows)
    assert counts == {"success": 1, "lost: out of view": 1, "stalled": 2}
    assert list(counts) == ["success", "lost: out of view", "stalled"]


def test_success_is_the_outcome_and_converged_the_image_alone():
    """A strict success is the outcome ``success``; a run that converged in the image
    but chatters or ends off its goal is converged, not a success; a row from before
    the strict success (no final jitter) is judged by the image alone for both."""
    old = {"settling_time_s": 1.0, "joint_limit_violations": 0}
    converged = old | {"final_jitter_rad_s2": 0.01}
    assert stats.is_success(converged | {"outcome": "success"})
    for outcome in ("chattering", "off goal"):
        row = converged | {"outcome": outcome}
        assert stats.is_converged(row) and not stats.is_success(row)
    assert not stats.is_converged(converged | {"outcome": "stalled"})
    # Rows from before the strict success: their "success" is the image's alone.
    assert stats.is_success(old) and stats.is_converged(old)
    assert stats.is_success(old | {"outcome": "success"})
    assert not stats.is_converged(old | {"target_lost_steps": 3})
    rows = [converged | {"outcome": o} for o in ("success", "chattering", "off goal", "lost")]
    assert stats.success_rate(rows)["k"] == 1
    assert stats.success_rate(rows, stats.is_converged)["k"] == 3


def test_the_summary_jitter_is_the_steady_one_as_in_the_comparison_table():
    """The sweep's jitter rows and `compare`'s jitter column are one quantity: the
    steady state's (second half of the run), as the errors beside them."""
    from qp_servo.outputs.table import COLUMNS
    from qp_servo.sweep.report import markdown

    table = [c.key for c in COLUMNS if c.title == "jitter"]
    sweep = [k for k in stats.MAIN_METRICS if k.startswith("jitter")]
    assert sweep == table == ["jitter_rad_s2_steady"]
    rows = [_row("a", s) | {"jitter_rad_s2": 3.0, "jitter_rad_s2_steady": 0.5} for s in range(3)]
    text = markdown(summarise_rows(rows, ["a"], ["pixel_noise_px"]))
    assert "## steady jitter (rad/s²) — `jitter_rad_s2_steady`" in text
    assert "`jitter_rad_s2`" not in text  # Whole-run jitter: in summary.json only.
