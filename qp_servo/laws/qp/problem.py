r"""The QP of a control step, assembled from mink tasks and limits as ``mink.build_ik``
assembles it, with fewer array operations.

The problem is mink's (``mink/solve_ik.py``, ``build_ik``): the tasks' weighted
residuals :math:`(W_i, e_i, \mu_i)` stacked into :math:`W` and :math:`e`,

.. math::

    H = W^T W + (\delta + \textstyle\sum_i \mu_i) I, \qquad c = -e^T W,

(a task without a residual adds its dense :math:`(H_i, c_i)`), and the active limits'
:math:`(G_j, h_j)` stacked into :math:`G \Delta q \le h`. Each task and limit still
computes its own terms: they are the definition of the QP. What differs is only the
glue: one ``np.concatenate`` per stack where mink's ``vstack``/``hstack`` wrappers
check and reshape every block, and the products through ``ndarray.dot`` (the same
BLAS calls as ``@``: syrk for :math:`W^T W`, gemv for :math:`e^T W`, without the
ufunc set-up). The operations on the numbers are the same ones in the same order, so
the problem is bit for bit mink's (``tests/test_qp_problem.py`` checks it on closed
loops of the QP law).

There are no equality constraints (the QP law has none).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import mink
import numpy as np
import qpsolvers
from mink.limits import Limit
from mink.tasks import BaseTask


class StepProblem(NamedTuple):
    """A step's QP and where each limit's rows are in its :math:`G, h`: ``rows[j]`` the
    slice of ``limits[j]``'s rows (empty for a limit inactive this step)."""

    problem: qpsolvers.Problem
    rows: tuple[slice, ...]


def assemble(
    configuration: mink.Configuration,
    tasks: Sequence[BaseTask],
    dt: float,
    damping: float = 1e-12,
    limits: Sequence[Limit] = (),
) -> StepProblem:
    """``mink.build_ik(configuration, tasks, dt, damping, limits)`` (no equality
    constraints; ``limits`` a sequence, as the QP law passes: mink's default of None,
    a configuration limit built on every call, is not offered), with the rows of each
    limit.

    Returns:
        The problem :math:`\\min \\tfrac12 \\Delta q^T H \\Delta q + c^T \\Delta q`
        s.t. :math:`G \\Delta q \\le h`, in ``qpsolvers.Problem`` (P = H, q = c), and
        the rows of each limit in :math:`G, h`.
    """
    jacobians: list[np.ndarray] = []
    errors: list[np.ndarray] = []
    mu = 0.0
    dense_h = dense_c = None
    for task in tasks:
        residual = task.compute_qp_residual(configuration)
        if residual is None:  # A task with a dense objective only (mink's contract).
            h_task, c_task = task.compute_qp_objective(configuration)
            dense_h = h_task if dense_h is None else dense_h + h_task
            dense_c = c_task if dense_c is None else dense_c + c_task
        else:
            jacobians.append(residual[0])
            errors.append(residual[1])
            mu += residual[2]
    if jacobians:
        w = np.concatenate(jacobians)
        nv = w.shape[1]  # The model's, without its attribute look-up.
        hessian = w.T.dot(w)  # ndarray.dot: the BLAS calls of @ (syrk, gemv), cheaper.
        linear = -np.concatenate(errors).dot(w)
    else:
        nv = configuration.model.nv
        hessian = np.zeros((nv, nv))
        linear = np.zeros(nv)
    # The diagonal through a view of the (C-contiguous) matrix, not the flat iterator.
    hessian.reshape(-1)[:: nv + 1] += damping + mu
    if dense_h is not None:
        hessian += dense_h
        linear += dense_c
    g_blocks: list[np.ndarray] = []
    h_blocks: list[np.ndarray] = []
    rows: list[slice] = []
    start = 0
    for limit in limits:
        constraint = limit.compute_qp_inequalities(configuration, dt)
        if constraint.G is not None or constraint.h is not None:  # mink: not inactive.
            g_blocks.append(constraint.G)
            h_blocks.append(constraint.h)
            rows.append(slice(start, start + len(constraint.h)))
            start += len(constraint.h)
        else:
            rows.append(slice(start, start))
    if not g_blocks:
        return StepProblem(qpsolvers.Problem(hessian, linear), tuple(rows))
    problem = qpsolvers.Problem(hessian, linear, np.concatenate(g_blocks), np.concatenate(h_blocks))
    return StepProblem(problem, tuple(rows))
