r"""What held a QP step's command: its active limit rows, read off the step's own
problem.

A row :math:`G_i \Delta q \le h_i` of a limit is active when the command's
:math:`\Delta q = T \dot q` meets it to :data:`ACTIVE_TOLERANCE` of :math:`|h_i|`
(solvers stop that close; an absolute slack of 1e-12 for the joint rows, rad or m, and
1e-9 for the visibility rows, px). The rows are those the limits gave the problem
(:class:`~.problem.StepProblem`), so nothing is derived twice: one product
:math:`G \Delta q` per step, and only when something reads the counts (a recording,
the events of a run): the law's step returns its command without it
(:class:`ActiveRows`). The visibility margin left is the limit's own
(:meth:`~.limits.visibility_limit.VisibilityLimit.margin_px`); the relaxed limits are
those of the law's full set that the solved set left out.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence

import mink
import numpy as np

from ..base import LawDiagnostics
from .assembly import QPAssembly
from .problem import StepProblem

#: A limit row counts as active within this fraction of its bound.
ACTIVE_TOLERANCE = 1e-3
#: Absolute slack of an active row: joint rows (rad or m), visibility rows (px).
_SLACK = 1e-12
_VISIBILITY_SLACK = 1e-9


class Diagnostics:
    """The diagnostics of a law's steps (module docstring), planned once per limit set of
    ``parts``: which rows of the set's problems are which named limit's.

    Args:
        parts: The law's tasks and limits.
    """

    def __init__(self, parts: QPAssembly) -> None:
        named = (
            (parts.configuration_limit, "position"),
            (parts.velocity_limit, "velocity"),
            (parts.acceleration_limit, "acceleration"),
            (parts.visibility_limit, "visibility"),
        )
        # Dropped in this order when a step is infeasible (the relaxed ones are missing).
        self.visibility = parts.visibility_limit
        optional = ((self.visibility, "visibility"), (parts.acceleration_limit, "acceleration"))
        #: Per limit set: (position in the set, name, absolute slack) of each named
        #: limit it holds, and the names it relaxed.
        self.plans: list[tuple[list[tuple[int, str, float]], tuple[str, ...]]] = []
        for used in parts.limit_sets:
            rows = []
            for limit, name in named:
                position = _index(used, limit)
                if position is not None:
                    slack = _VISIBILITY_SLACK if limit is self.visibility else _SLACK
                    rows.append((position, name, slack))
            relaxed = tuple(
                name
                for limit, name in optional
                if limit is not None and _index(used, limit) is None
            )
            self.plans.append((rows, relaxed))

    def __call__(self, index: int, step: StepProblem, dq: np.ndarray) -> LawDiagnostics:
        """The diagnostics of a step solved with limit set ``index`` (whose problem is
        ``step``) at :math:`\\Delta q` = ``dq`` (nv,)."""
        rows, relaxed = self.plans[index]
        margin = float("nan") if self.visibility is None else self.visibility.margin_px()
        return LawDiagnostics(ActiveRows(rows, step, dq), margin, relaxed)


class ActiveRows(Mapping[str, int]):
    """The number of active rows of each named limit at one step (only the limits with
    some), counted on first read from the step's own :math:`G, h` and :math:`\\Delta q`
    (module docstring), which it then lets go.

    Args:
        rows: (position in the step's limit set, name, absolute slack) of each named
            limit (:attr:`Diagnostics.plans`).
        step: The step's problem and the rows of each of its limits.
        dq: The step's :math:`\\Delta q = T \\dot q` (nv,).
    """

    __slots__ = ("_counts", "_inputs")

    def __init__(
        self, rows: Sequence[tuple[int, str, float]], step: StepProblem, dq: np.ndarray
    ) -> None:
        self._inputs: tuple | None = (rows, step, dq)
        self._counts: dict[str, int] | None = None

    def _resolved(self) -> dict[str, int]:
        if self._counts is None:
            rows, step, dq = self._inputs
            self._counts = _count_active(rows, step, dq)
            self._inputs = None  # The problem's arrays are not kept with the record.
        return self._counts

    def __getitem__(self, name: str) -> int:
        return self._resolved()[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._resolved())

    def __len__(self) -> int:
        return len(self._resolved())

    def __repr__(self) -> str:
        return repr(self._resolved())

    def __reduce__(self):  # Pickled (e.g. to a sweep's parent process) as its counts.
        return dict, (self._resolved(),)


def _count_active(
    rows: Sequence[tuple[int, str, float]], step: StepProblem, dq: np.ndarray
) -> dict[str, int]:
    """Per named limit, its rows of ``step`` that ``dq`` meets (module docstring)."""
    problem = step.problem
    active: dict[str, int] = {}
    if problem.G is None:
        return active
    motion = problem.G.dot(dq)
    bound = problem.h - ACTIVE_TOLERANCE * np.abs(problem.h)
    for position, name, slack in rows:
        block = step.rows[position]
        if block.start < block.stop:
            count = int(np.count_nonzero(motion[block] >= bound[block] - slack))
            if count:
                active[name] = count
    return active


def _index(limits: Sequence[mink.Limit], limit: mink.Limit | None) -> int | None:
    """The position of ``limit`` (by identity) in ``limits``, None if absent."""
    if limit is None:
        return None
    return next((i for i, x in enumerate(limits) if x is limit), None)
