"""Tests of the comparison table (qp_servo.table)."""

from __future__ import annotations

import csv
import io
import json

import pytest

from qp_servo.outputs.table import COLUMNS, DASH, TEXT_WIDTH, format_table


def _metrics(name: str, **overrides) -> dict:
    m = {
        "controller": name,
        "mae_px_steady": 18.1834,
        "center_error_px_steady": 27.8,
        "depth_error_m_steady": 0.0288,
        "jitter_rad_s2": 10.188,
        "chatter_hz": 34.9,
        "settling_time_s": None,
        "joint_limit_violations": 0,
        "velocity_limit_violations": 12,
        "target_lost_steps": 0,
        "solver_failures": 3,
        "step_time_us_median": 377.4,
    }
    return m | overrides


RUNS = [
    _metrics("paper-a"),
    _metrics("paper-b", depth_error_m_steady=None),
    _metrics("qp", mae_px_steady=0.26, settling_time_s=0.84, step_time_us_median=12345.6),
    _metrics("qp-triangle"),
]


def test_text_is_aligned_and_fits_100_columns() -> None:
    text = format_table(RUNS)
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= TEXT_WIDTH
    assert "|" not in text  # Plain text, not Markdown.
    # Header (two lines), a rule, one row per run, a note.
    assert len(lines) == 3 + len(RUNS) + 1
    rule = lines[2]
    # Every row's cells end where the rule's dashes end (right-aligned numbers).
    ends = [i + 1 for i in range(len(rule)) if rule[i] == "-" and rule[i + 1 : i + 2] != "-"]
    for row in lines[3 : 3 + len(RUNS)]:
        for end in ends[1:]:
            assert row[end - 1] != " ", (row, end)
    assert lines[3].split()[0] == "paper-a" and lines[5].split()[0] == "qp"


def test_values_units_and_dashes() -> None:
    lines = format_table(RUNS).splitlines()
    cells = {line.split()[0]: line.split() for line in lines[3 : 3 + len(RUNS)]}
    assert cells["paper-a"][1:4] == ["18.18", "27.80", "2.88"]  # depth in cm
    assert cells["paper-b"][3] == DASH  # None is a dash.
    assert cells["paper-a"][6] == DASH and cells["qp"][6] == "0.84"
    assert cells["qp"][-1] == "12346"
    assert "cm" in lines[1] and "px" in lines[1]


def test_long_name_widens_only_its_column() -> None:
    runs = [_metrics("a-rather-long-controller-name"), _metrics("qp")]
    lines = format_table(runs).splitlines()
    widths = {len(line) for line in lines[3:5]}
    assert len(widths) == 1


def test_markdown() -> None:
    lines = format_table(RUNS, "markdown").splitlines()
    assert lines[0].startswith("| controller |") and lines[1].startswith("|:---|")
    assert len(lines) == 2 + len(RUNS)
    shown = [c for c in COLUMNS if not c.timing]  # The step time stays in the terminal.
    assert all(line.count("|") == len(shown) + 1 for line in lines)
    assert "| paper-b | 18.18 | 27.80 | - |" in lines[3]


def test_csv_and_json_carry_full_precision() -> None:
    rows = list(csv.DictReader(io.StringIO(format_table(RUNS, "csv"))))
    assert [r["controller"] for r in rows] == ["paper-a", "paper-b", "qp", "qp-triangle"]
    assert float(rows[0]["mae_px_steady"]) == 18.1834
    assert float(rows[0]["depth_error_cm_steady"]) == pytest.approx(2.88)
    assert rows[1]["depth_error_cm_steady"] == ""
    data = json.loads(format_table(RUNS, "json"))
    assert data[1]["depth_error_cm_steady"] is None
    assert data[2]["settling_time_s"] == 0.84 and data[0]["solver_failures"] == 3


def test_unknown_format() -> None:
    with pytest.raises(ValueError, match="unknown table format 'html'"):
        format_table(RUNS, "html")


def test_the_image_error_column_is_named_for_the_target_kind() -> None:
    """A marker's runs show a corner error, a sphere's a centre error (not 'centre' for
    both); mixed kinds say 'image'."""
    sphere = {"controller": "qp", "target": "sphere", "center_error_px_steady": 0.4}
    marker = {"controller": "qp-points", "target": "marker", "center_error_px_steady": 0.5}
    assert format_table([marker]).splitlines()[0].split()[2] == "corner"
    assert format_table([sphere]).splitlines()[0].split()[2] == "centre"
    assert format_table([sphere, marker]).splitlines()[0].split()[2] == "image"
    assert "corner, depth, jitter: steady state" in format_table([marker])
    assert "| corner px |" in format_table([marker], "markdown")


def test_the_markdown_table_has_no_timings() -> None:
    """A page's table is regenerated and compared: a time of this machine cannot be in it."""
    run = {"controller": "qp", "step_time_us_median": 187.0, "center_error_px_steady": 0.41}
    markdown = format_table([run], "markdown")
    assert "step us" not in markdown and "187" not in markdown
    assert "187" in format_table([run])  # The terminal's table keeps it.
