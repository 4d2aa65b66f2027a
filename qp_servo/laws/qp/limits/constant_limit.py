"""A limit whose inequalities depend on the control period only, computed once.

mink evaluates every limit every step; a joint velocity limit's (G, h) is the same at
every step of a run with a fixed period, so :class:`ConstantLimit` computes it once
per period and reuses it.
"""

from __future__ import annotations

import mink


class ConstantLimit(mink.Limit):
    """A limit whose inequalities depend on the period only: computed once per period."""

    def __init__(self, limit: mink.Limit) -> None:
        self.limit = limit
        self._cache: tuple[float, mink.Constraint] | None = None

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float):
        if self._cache is None or self._cache[0] != dt:
            self._cache = (dt, self.limit.compute_qp_inequalities(configuration, dt))
        return self._cache[1]
