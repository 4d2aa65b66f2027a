"""A task whose QP terms do not depend on the configuration, computed once.

mink evaluates every task every step. A uniform damping task (its residual is
cost * I and 0) is the same at every step of a run, so its residual is computed once
and then reused (the limits' counterpart: :mod:`..limits.constant_limit`).
"""

from __future__ import annotations

import mink
from mink.tasks import BaseTask


class ConstantResidualTask(BaseTask):
    """A task whose weighted residual does not depend on q: computed once, then reused.

    Only valid for tasks like ``mink.DampingTask`` (residual cost * I and zero error).
    """

    def __init__(self, task: mink.Task, configuration: mink.Configuration) -> None:
        self.task = task
        self._residual = task.compute_qp_residual(configuration)

    def compute_qp_objective(self, configuration: mink.Configuration) -> mink.Objective:
        return self.task.compute_qp_objective(configuration)

    def compute_qp_residual(self, configuration: mink.Configuration):
        return self._residual
