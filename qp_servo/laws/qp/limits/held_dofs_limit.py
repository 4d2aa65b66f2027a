r"""The dofs of the law's model that the law does not control, held: :math:`\Delta q_i = 0`.

A law's model may have more dofs than controlled joints (``--joints a,b`` on a longer
arm); their rows keep the QP from moving them.
"""

from __future__ import annotations

import mink
import numpy as np


class HeldDofsLimit(mink.Limit):
    """Dofs of the law's model that are not controlled: :math:`\\Delta q_i = 0`."""

    def __init__(self, nv: int, dofs: np.ndarray) -> None:
        rows = np.eye(nv)[dofs]
        self._constraint = mink.Constraint(G=np.vstack([rows, -rows]), h=np.zeros(2 * len(dofs)))

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float):
        return self._constraint
