"""The QP's Pareto front from a sweep of its weights.

Reads the rows of ``qp-servo sweep benchmarks/specs/qp_pareto.toml --out DIR`` and,
per setting of the swept law options, the mean over seeds (with the 95 % bootstrap
interval of :func:`qp_servo.sweep.stats.describe`) of the steady centre error (px),
the steady depth error (mm) and the jitter (RMS commanded joint acceleration, rad/s²).
A setting is on the front when no other setting is at least as good on all three and
better on one (means compared). Writes ``DIR/pareto.md`` (the table, front marked) and
``DIR/pareto.png`` (centre and depth error against jitter, front highlighted), and
prints the table.

Usage::

    python benchmarks/pareto.py out/qp_pareto [--reference out/qp_pareto_reference]

``--reference`` names a sweep of ``qp_pareto_reference.toml`` (paper-c and the ``qp``
preset on the same seeds and noise): the jitter ratio paper-c / setting is reported.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from qp_servo.sweep import read_rows
from qp_servo.sweep.stats import describe

OBJECTIVES = (
    ("center_error_px_steady", "centre px", 1.0),
    ("depth_error_m_steady", "depth mm", 1000.0),
    ("jitter_rad_s2", "jitter rad/s²", 1.0),
)


def settings(rows: list[dict]) -> dict[tuple, list[dict]]:
    """Rows grouped by the values of the swept law options (``law.*`` columns)."""
    keys = sorted(
        {k for row in rows for k in row if k.startswith("law.") and row.get(k) is not None}
    )
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        if row.get("error"):
            continue
        groups.setdefault(tuple((k, row[k]) for k in keys), []).append(row)
    return groups


def front(means: np.ndarray) -> np.ndarray:
    """Mask of the non-dominated rows of ``means`` (n x objectives, lower is better)."""
    n = len(means)
    keep = np.ones(n, dtype=bool)
    for i in range(n):
        better_eq = np.all(means <= means[i], axis=1)
        strictly = np.any(means < means[i], axis=1)
        if np.any(better_eq & strictly):
            keep[i] = False
    return keep


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep", type=Path, help="the output folder of the Pareto sweep")
    parser.add_argument("--reference", type=Path, help="the output folder of the reference")
    args = parser.parse_args(argv)
    groups = settings(read_rows(args.sweep))
    if not groups:
        print(f"no successful rows in {args.sweep}", file=sys.stderr)
        return 2
    names = list(groups)
    stats = {
        name: {key: describe([r[key] * scale for r in rows]) for key, _, scale in OBJECTIVES}
        for name, rows in groups.items()
    }
    means = np.array([[stats[n][k]["mean"] for k, _, _ in OBJECTIVES] for n in names])
    on_front = front(means)
    paper_c = None
    if args.reference is not None:
        ref = [r for r in read_rows(args.reference) if r["controller"] == "paper-c"]
        paper_c = describe([r["jitter_rad_s2"] for r in ref])["mean"]
    head = [k.removeprefix("law.") for k, _ in names[0]]
    cols = head + [label for _, label, _ in OBJECTIVES] + ["seeds", "front"]
    if paper_c is not None:
        cols.insert(-2, "paper-c / jitter")
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    order = np.argsort(means[:, 2])
    for i in order:
        name = names[i]
        cells = [f"{v:g}" if isinstance(v, int | float) else str(v) for _, v in name]
        for key, _, _ in OBJECTIVES:
            d = stats[name][key]
            cells.append(f"{d['mean']:.3f} [{d['ci_low']:.3f}, {d['ci_high']:.3f}]")
        if paper_c is not None:
            cells.append(f"{paper_c / means[i, 2]:.0f}")
        cells += [str(len(groups[name])), "**yes**" if on_front[i] else ""]
        lines.append("| " + " | ".join(cells) + " |")
    table = "\n".join(lines)
    note = (
        f"Means over seeds with 95 % bootstrap intervals; {int(on_front.sum())} of "
        f"{len(names)} settings are non-dominated (centre, depth, jitter)."
    )
    if paper_c is not None:
        note += f" paper-c's jitter on the same seeds: {paper_c:.2f} rad/s²."
    (args.sweep / "pareto.md").write_text(table + "\n\n" + note + "\n")
    print(table + "\n\n" + note)
    _plot(args.sweep / "pareto.png", means, on_front)
    return 0


def _plot(path: Path, means: np.ndarray, on_front: np.ndarray) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, col, label in (
        (axes[0], 0, "steady centre error (px)"),
        (axes[1], 1, "steady depth error (mm)"),
    ):
        ax.scatter(means[~on_front, 2], means[~on_front, col], c="0.6", label="dominated")
        ax.scatter(means[on_front, 2], means[on_front, col], c="#0072B2", label="Pareto front")
        ax.set_xlabel("jitter (rad/s²)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend()
    fig.suptitle("QP settings under 0.5 px noise (means over seeds)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
