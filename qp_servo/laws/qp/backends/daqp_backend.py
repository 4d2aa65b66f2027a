"""DAQP called directly: qpsolvers' wrapper costs as much as DAQP's solve itself on these
small problems (6-7 variables, 40 inequalities: about 10 us)."""

from __future__ import annotations

import daqp
import numpy as np
import qpsolvers


class DaqpBackend:
    """DAQP called directly: qpsolvers' wrapper costs as much as the solve itself.

    ``G x <= h`` is passed as DAQP's two-sided ``-1e30 <= G x <= h``; the lower bound
    (the same every step of a given size) is built once per number of rows."""

    def __init__(self) -> None:
        self._lower = np.empty(0)

    def solve(self, problem: qpsolvers.Problem) -> np.ndarray | None:
        try:
            m = len(problem.h)
            if len(self._lower) != m:
                self._lower = np.full(m, -1e30)
            x, _, exitflag, _ = daqp.solve(problem.P, problem.q, problem.G, problem.h, self._lower)
        except Exception:  # A backend error is a failed solve, never a crash.
            return None
        return x if exitflag > 0 else None
