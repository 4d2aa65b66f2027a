"""QP backends behind one small interface (as qpsolvers does): a backend solves a
``qpsolvers.Problem`` (P, q, G, h; no equalities) and returns x, or None if it failed.

:func:`make_backend` takes a name from :func:`available_solvers` or a backend object,
so a caller (a benchmark, a test) can pass its own backend to the QP law, e.g. one
that records or times every problem, or one that always fails.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
import qpsolvers

from ....exceptions import InvalidController
from .daqp_backend import DaqpBackend
from .osqp_persistent_backend import OsqpPersistentBackend
from .qpsolvers_backend import QpsolversBackend

PERSISTENT_OSQP = "osqp-persistent"


@runtime_checkable
class QPBackend(Protocol):
    """Solves min 1/2 x^T P x + q^T x s.t. G x <= h."""

    def solve(self, problem: qpsolvers.Problem) -> np.ndarray | None:
        """The minimiser, or None if the backend failed (never raises)."""
        ...


def available_solvers() -> list[str]:
    """Backend names: the installed qpsolvers backends, plus persistent OSQP."""
    names = list(qpsolvers.available_solvers)
    if "osqp" in names:
        names.append(PERSISTENT_OSQP)
    return names


def make_backend(solver: str | QPBackend) -> QPBackend:
    """A backend object from a name (a new one per call) or the object itself.

    Raises:
        InvalidController: For an unknown or uninstalled backend name.
    """
    if not isinstance(solver, str):
        if not isinstance(solver, QPBackend):
            raise InvalidController(f"a QP backend needs a solve(problem) method, got {solver!r}")
        return solver
    if solver not in available_solvers():
        raise InvalidController(
            f"unknown or uninstalled solver {solver!r} "
            f"(choose from: {', '.join(available_solvers())})"
        )
    if solver == "daqp":
        return DaqpBackend()
    if solver == PERSISTENT_OSQP:
        return OsqpPersistentBackend()
    return QpsolversBackend(solver)
