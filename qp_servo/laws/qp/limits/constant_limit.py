"""TODO."""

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
