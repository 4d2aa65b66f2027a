r"""OSQP used properly: one persistent problem, updated and warm-started each step.

Calling OSQP through ``qpsolvers.solve_problem`` sets a new problem up every call
(factorisation included) and uses loose default tolerances: the design notes
measured velocities off by up to 0.5 rad/s and a 4 % bound overshoot that way. Here
the problem is set up once with a dense sparsity pattern; each step updates
:math:`P`, :math:`q`, :math:`A`, :math:`u` in place, starts from the previous
solution, and solves with tight tolerances and solution polishing.

OSQP's form is :math:`\min \tfrac12 x^T P x + q^T x` s.t. :math:`l \le A x \le u`; the
mink problem :math:`G x \le h` maps to :math:`A = G`, :math:`l = -\infty`, :math:`u = h`.
"""

from __future__ import annotations

import numpy as np
import osqp
import qpsolvers
from scipy import sparse

#: Tolerances tight enough that velocity bounds hold to ~1e-9 after polishing.
SETTINGS = {
    "eps_abs": 1e-9,
    "eps_rel": 1e-9,
    "polishing": True,
    "max_iter": 20000,
    "verbose": False,
    "warm_starting": True,
}


class OsqpPersistentBackend:
    """A warm-started OSQP problem whose data are updated every solve."""

    def __init__(self, **settings) -> None:
        self.settings = SETTINGS | settings
        self._solver: osqp.OSQP | None = None
        self._shape: tuple[int, int] | None = None

    def solve(self, problem: qpsolvers.Problem) -> np.ndarray | None:
        """Solve ``problem`` (P, q, G, h; no equalities); None if OSQP failed."""
        p_dense = np.triu(np.asarray(problem.P, dtype=float))
        g = np.asarray(problem.G, dtype=float)
        h = np.asarray(problem.h, dtype=float)
        n, m = p_dense.shape[0], g.shape[0]
        rows_p, cols_p = np.triu_indices(n)
        # Column-major (CSC) order of the dense patterns.
        order_p = np.lexsort((rows_p, cols_p))
        px = p_dense[rows_p[order_p], cols_p[order_p]]
        ax = g.T.ravel()  # Dense CSC data of A = G: column by column.
        lower = np.full(m, -np.inf)
        if self._solver is None or self._shape != (n, m):
            p_csc = sparse.csc_matrix((px, (rows_p[order_p], cols_p[order_p])), shape=(n, n))
            rows_a, cols_a = np.meshgrid(np.arange(m), np.arange(n), indexing="xy")
            a_csc = sparse.csc_matrix((ax, (rows_a.ravel(), cols_a.ravel())), shape=(m, n))
            self._solver = osqp.OSQP()
            self._solver.setup(
                p_csc, np.asarray(problem.q, float), a_csc, lower, h, **self.settings
            )
            self._shape = (n, m)
        else:
            self._solver.update(Px=px, q=np.asarray(problem.q, float), Ax=ax, l=lower, u=h)
        result = self._solver.solve(raise_error=False)  # A failure is a status, not a raise.
        if result.info.status_val not in (1, 2):  # solved, solved inaccurate.
            return None
        return np.asarray(result.x, dtype=float)
