"""The status word a law returns with each command (one definition for the whole
project: laws, metrics and recordings read it from here)."""

from __future__ import annotations

from enum import StrEnum


class LawStatus(StrEnum):
    """What a law did this step.

    Members compare equal to their value (``LawStatus.OK == "ok"``), so metrics and
    JSON can use the plain words.

    - ``OK``: features were measured and the law solved normally.
    - ``HELD``: no new frame arrived (a dropped frame, or a delayed camera's first
      steps): the previous command is held.
    - ``LOST``: a frame arrived without usable features: the law brakes.
    - ``RELAXED``: the QP was infeasible and was solved without its visibility limit
      (and, if still infeasible, without its acceleration limit).
    - ``FALLBACK``: the QP failed; the law decelerated within its bounds.
    """

    OK = "ok"
    HELD = "held"
    LOST = "lost"
    RELAXED = "relaxed"
    FALLBACK = "fallback"

    @property
    def code(self) -> int:
        """A small integer per status, for plots (ok 0, held 1, lost 2, relaxed 3,
        fallback 4)."""
        return _CODES[self]

    def __str__(self) -> str:
        return self.value


_CODES = {status: i for i, status in enumerate(LawStatus)}
