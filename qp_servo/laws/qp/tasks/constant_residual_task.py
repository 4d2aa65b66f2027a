"""Caching for tasks and limits whose QP terms do not depend on the configuration.

mink evaluates every task and limit every step. A joint velocity limit (G, h) and a
uniform damping task (its residual is cost * I and 0) are the same at every step of a
run with a fixed period, so they are computed once and then reused.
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
