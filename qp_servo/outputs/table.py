"""The comparison table of several runs, as aligned text, Markdown, CSV or JSON.

:func:`format_table` shows the main metrics of each run (one row per controller):
steady-state pixel and depth errors and jitter, chatter, settling time, limit violations,
lost-target steps, solver failures and the median step time. ``text`` (the default)
is aligned plain text with a two-line header that fits 100 columns for the usual
controller names; ``markdown`` is the same table for a page, without the timings (they
differ from run to run; a page's table is checked against its command); ``csv`` and ``json``
carry the full-precision values under their metric keys. A missing value (``None``,
e.g. no steady state) is a dash in the text forms, empty in CSV and ``null`` in JSON.
"""

from __future__ import annotations

import csv
import io
import math
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace

from ..json_files import dumps
from ..targets.registry import target_kind, target_kinds

#: The formats :func:`format_table` writes.
FORMATS = ("text", "markdown", "csv", "json")
#: Width the text table is meant to fit.
TEXT_WIDTH = 100
#: What a missing value shows in the text forms.
DASH = "-"


@dataclass(frozen=True)
class Column:
    """One column: the metric key, its two header lines, a unit, a scale and a format."""

    key: str
    title: str
    unit: str
    fmt: str = ".2f"
    scale: float = 1.0
    #: A time of this machine (differs from run to run): not in the Markdown table,
    #: the one pages carry and check against their command.
    timing: bool = False

    def value(self, metrics: Mapping[str, object]):
        """The metric scaled to the column's unit, or None."""
        value = metrics.get(self.key)
        if value is None or isinstance(value, str):
            return value
        if isinstance(value, float) and not math.isfinite(value):
            return None
        return value * self.scale if self.scale != 1.0 else value

    def text(self, metrics: Mapping[str, object]) -> str:
        value = self.value(metrics)
        if value is None:
            return DASH
        if isinstance(value, str):
            return value
        return format(value, self.fmt)


COLUMNS: tuple[Column, ...] = (
    Column("controller", "controller", "", fmt="s"),
    Column("mae_px_steady", "MAE", "px"),
    Column("center_error_px_steady", "centre", "px"),
    Column("depth_error_m_steady", "depth", "cm", scale=100.0),
    Column("jitter_rad_s2_steady", "jitter", "rad/s^2", fmt=".3f"),
    Column("chatter_hz", "chatter", "Hz", fmt=".1f"),
    Column("settling_time_s", "settle", "s"),
    Column("joint_limit_violations", "joint", "viol.", fmt="d"),
    Column("velocity_limit_violations", "vel.", "viol.", fmt="d"),
    Column("target_lost_steps", "lost", "steps", fmt="d"),
    Column("solver_failures", "QP", "fails", fmt="d"),
    Column("step_time_us_median", "step", "us", fmt=".0f", timing=True),
)

_NOTE = "MAE, {image}, depth, jitter: steady state (second half of the run); step: median law time."


def image_error_title(runs: Sequence[Mapping[str, object]]) -> str:
    """The image-error column's title: what the runs' target kind measures (``centre``
    for a sphere, ``corner`` for a marker), ``image`` for mixed kinds."""
    kinds = {str(m.get("target", "sphere")) for m in runs}
    if len(kinds) != 1:
        return "image"
    kind = kinds.pop()
    if kind not in target_kinds():
        return "image"
    return target_kind(kind).image_error_name.split()[0]


def _columns(runs: Sequence[Mapping[str, object]]) -> tuple[Column, ...]:
    """:data:`COLUMNS`, the image error titled for the runs' target kind."""
    title = image_error_title(runs)
    return tuple(
        replace(c, title=title) if c.key == "center_error_px_steady" else c for c in COLUMNS
    )


def format_table(runs: Sequence[Mapping[str, object]], fmt: str = "text") -> str:
    """The main metrics of several runs (their metrics dicts) as a table.

    Args:
        runs: One metrics dict per run (``RunResult.metrics``), in the row order.
        fmt: ``text`` (aligned, within :data:`TEXT_WIDTH` columns for the usual names),
            ``markdown``, ``csv`` or ``json``.

    Raises:
        ValueError: For another ``fmt``.
    """
    writers: dict[str, Callable[[Sequence[Mapping[str, object]]], str]] = {
        "text": _text,
        "markdown": _markdown,
        "csv": _csv,
        "json": _json,
    }
    if fmt not in writers:
        raise ValueError(f"unknown table format {fmt!r} (choose from: {', '.join(FORMATS)})")
    return writers[fmt](runs)


def _text(runs: Sequence[Mapping[str, object]]) -> str:
    columns = _columns(runs)
    cells = [[c.text(m) for c in columns] for m in runs]
    widths = [
        max([len(c.title), len(c.unit)] + [len(row[i]) for row in cells])
        for i, c in enumerate(columns)
    ]

    def line(parts: Sequence[str]) -> str:
        first = parts[0].ljust(widths[0])
        rest = [p.rjust(w) for p, w in zip(parts[1:], widths[1:], strict=True)]
        return "  ".join([first, *rest]).rstrip()

    rule = "  ".join("-" * w for w in widths)
    lines = [
        line([c.title for c in columns]),
        line([c.unit for c in columns]),
        rule,
        *(line(row) for row in cells),
        _NOTE.format(image=image_error_title(runs)),
    ]
    return "\n".join(lines)


def _markdown(runs: Sequence[Mapping[str, object]]) -> str:
    def head(c: Column) -> str:
        return f"{c.title} {c.unit}".strip()

    columns = tuple(c for c in _columns(runs) if not c.timing)
    lines = [
        "| " + " | ".join(head(c) for c in columns) + " |",
        "|" + "|".join(":---" if i == 0 else "---:" for i in range(len(columns))) + "|",
    ]
    lines += ["| " + " | ".join(c.text(m) for c in columns) + " |" for m in runs]
    return "\n".join(lines)


def _header(c: Column) -> str:
    """A CSV/JSON column name: the metric key with the column's unit when rescaled."""
    return c.key.removesuffix("_m_steady") + "_cm_steady" if c.scale != 1.0 else c.key


def _csv(runs: Sequence[Mapping[str, object]]) -> str:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow([_header(c) for c in COLUMNS])
    for m in runs:
        writer.writerow(["" if (v := c.value(m)) is None else v for c in COLUMNS])
    return out.getvalue().rstrip("\n")


def _json(runs: Sequence[Mapping[str, object]]) -> str:
    rows = [{_header(c): c.value(m) for c in COLUMNS} for m in runs]
    return dumps(rows, indent=2)


def print_table(runs: Sequence[dict], fmt: str = "text", file=None) -> None:
    """Print the comparison table of run metrics (:func:`format_table`)."""
    print(format_table(runs, fmt), file=file or sys.stdout)
