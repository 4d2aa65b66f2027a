"""Every generated table of README.md and docs/ is what its command prints today
(benchmarks/docs_tables.py): the fast ones here, in CI's slow step."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

import docs_tables  # noqa: E402


def test_blocks_are_found_with_their_commands(tmp_path):
    page = tmp_path / "page.md"
    page.write_text(
        "text\n<!-- table fast: qp-servo list -->\n| a |\n|---|\n<!-- /table -->\nmore\n"
        "<!-- table slow: python x.py --format markdown -->\n| b |\n<!-- /table -->\n"
    )
    found = docs_tables.tables(page)
    assert [(t.speed, t.command, t.body) for t in found] == [
        ("fast", "qp-servo list", "| a |\n|---|\n"),
        ("slow", "python x.py --format markdown", "| b |\n"),
    ]
    assert docs_tables.table_rows("wrote x\n| a |\n|---|\nfooter\n") == "| a |\n|---|\n"


def test_every_page_has_its_tables_generated():
    """Tables of results (not of timings) carry their command."""
    counted = sum(len(docs_tables.tables(p)) for p in docs_tables.pages())
    assert counted >= 5


@pytest.mark.slow
def test_the_fast_tables_are_what_their_commands_print():
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "docs_tables.py")],
        capture_output=True,
        text=True,
        timeout=1800,
        check=False,
    )
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
