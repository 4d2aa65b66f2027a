"""DAQP called directly: qpsolvers' wrapper costs as much as DAQP's solve itself on these
small problems (6-7 variables, 40 inequalities: about 10 us)."""

from __future__ import annotations

import daqp
import numpy as np
import qpsolvers


class DaqpBackend:
    """DAQP called directly: qpsolvers' wrapper costs as much as the solve itself."""

    def solve(self, problem: qpsolvers.Problem) -> np.ndarray | None:
        try:
            x, _, exitflag, _ = daqp.solve(
                problem.P, problem.q, problem.G, problem.h, np.full(len(problem.h), -1e30)
            )
        except Exception:  # A backend error is a failed solve, never a crash.
            return None
        return x if exitflag > 0 else None
