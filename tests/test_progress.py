"""Progress lines: redrawn on a terminal, a few lines at most in a file or pipe."""

from __future__ import annotations

import io

from qp_servo.outputs.progress import Progress


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_off_a_terminal_a_line_at_most_every_interval_and_one_at_the_end():
    out, clock = io.StringIO(), Clock()
    bar = Progress(1000, "steps", stream=out, interval_s=5.0, clock=clock)
    for step in range(1, 1001):
        clock.now = step * 0.02  # 20 s in all, an update every 20 ms.
        bar(step)
    bar.close()
    lines = out.getvalue().splitlines()
    # The first update, then one per 5 s (at 5, 10, 15 s), and the last at 20 s.
    assert len(lines) == 5, lines
    assert lines[-1].startswith("[" + "#" * 30 + "] 1000/1000 steps")


def test_notes_do_not_add_lines():
    """compare's 'X done' and the sweep's 'N left' on every update: still a few lines."""
    out, clock = io.StringIO(), Clock()
    bar = Progress(50, "cells", stream=out, interval_s=5.0, clock=clock)
    for _ in range(50):
        clock.now += 0.1
        bar.advance("a note")
    assert len(out.getvalue().splitlines()) == 2  # The first and the last.


def test_on_a_terminal_one_line_is_redrawn():
    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    out, clock = Terminal(), Clock()
    bar = Progress(10, "steps", stream=out, clock=clock)
    for step in range(1, 11):
        bar(step)
    bar.close()
    assert out.getvalue().count("\r") == 10 and out.getvalue().count("\n") == 1


def test_update_sets_the_amount_and_the_note():
    """compare's steps within its runs, with the runs done as the note."""
    out, clock = io.StringIO(), Clock()
    bar = Progress(100, "steps", stream=out, interval_s=5.0, clock=clock)
    bar.update(0, "0/2 controllers done")
    clock.now = 6.0
    bar.update(37, "0/2 controllers done")
    bar.update(100, "2/2 controllers done")
    lines = out.getvalue().splitlines()
    assert len(lines) == 3 and "37/100 steps" in lines[1]
    assert lines[1].endswith("0/2 controllers done")
    assert lines[-1].startswith("[" + "#" * 30 + "] 100/100 steps")
