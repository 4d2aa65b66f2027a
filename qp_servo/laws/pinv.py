r"""The paper's pseudo-inverse law (eq. 5), with the errata corrected.

.. math::

    \dot q = J_c(q)^+ \, L^+ \, (-\lambda e)

:math:`L` is the descriptor's interaction matrix, :math:`-\lambda e` the commanded
feature velocity (erratum 3: not the measured pixel velocities), and :math:`J_c` the
Jacobian of the camera twist taken at the camera site in the optical frame, which is
the exact form of the paper's :math:`J^+ J_c^{ee}` (erratum 2). Plain Moore-Penrose
pseudo-inverses, as in the paper: no damping, no limits. When no features are
available the law commands zero velocity (the servos then brake the arm).
"""

from __future__ import annotations

import numpy as np

from .base import TwistLaw
from .settings import PinvSettings


class PseudoInverseLaw(TwistLaw):
    """Eq. 5: joint velocities from the pseudo-inverse of L and of the camera Jacobian."""

    name = "pinv"
    SETTINGS = PinvSettings  # Its default gain, lambda = 2 /s: how it was chosen, presets.py.

    def camera_twist(
        self, error: np.ndarray, interaction: np.ndarray, gain: float | None = None
    ) -> np.ndarray:
        r"""The camera twist :math:`\xi = L^+ (-\lambda e)` in the optical frame."""
        gain = self.gain if gain is None else gain
        return np.linalg.pinv(interaction) @ (-gain * error)
