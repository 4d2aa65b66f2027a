"""Any backend of ``qpsolvers.solve_problem``, by name (osqp, quadprog, proxqp, ...)."""

from __future__ import annotations

import numpy as np
import qpsolvers


class QpsolversBackend:
    """Any backend of ``qpsolvers.solve_problem`` by name."""

    def __init__(self, name: str) -> None:
        self.name = name

    def solve(self, problem: qpsolvers.Problem) -> np.ndarray | None:
        try:
            solution = qpsolvers.solve_problem(problem, solver=self.name)
        except Exception:  # A backend error is a failed solve, never a crash.
            return None
        return solution.x if solution.found else None
