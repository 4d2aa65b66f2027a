r"""The paper's resolved-rates law (eq. 6), in the reading of design.md (erratum 4).

Eq. 6 as printed is ambiguous (taken literally it equals eq. 5). Its text says: the
direction of motion comes from the end-effector velocity of eq. 5, the magnitude
from the feature error. The reading adopted (``reading="design"``):

.. math::

    \xi_{5} = L^+ (-e), \qquad
    \xi = \frac{\xi_5}{\|\xi_5\|} \min\!\big(k_{rr}\, \mathrm{MAE}(e),\ \xi_{max}\big),
    \qquad \dot q = J_c^+ \xi

with :math:`\mathrm{MAE}(e)` the mean absolute feature error in pixels (for a
descriptor whose features are not pixels, e.g. ``sphere``, the error is first
scaled to pixels by the descriptor's pixel scale), :math:`k_{rr}` in (m/s or rad/s)
per px and :math:`\xi_{max}` a cap on the twist norm. The norm is that of the whole
twist (m/s and rad/s mixed, as the paper's formula has it). ``reading="literal"``
takes eq. 6 as printed, i.e. eq. 5 with gain :math:`k_{rr}`: kept only so the two
readings can be compared.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import InvalidController
from .base import TwistLaw

READINGS = ("design", "literal")


class ResolvedRatesLaw(TwistLaw):
    """Eq. 6: direction from eq. 5, magnitude from the feature error.

    Args:
        gain: :math:`k_{rr}` in twist units per unit of MAE (per px) and per s.
        max_twist: :math:`\\xi_{max}`, the cap on the twist norm.
        reading: ``design`` (default) or ``literal``.
        (other arguments as :class:`~qp_servo.controllers.base.Controller`)
    """

    law = "resolved_rates"
    DEFAULT_GAIN = 0.004  # k_rr per px of MAE; how it was chosen: presets.py.

    def __init__(self, *args, max_twist: float = 0.5, reading: str = "design", **kwargs):
        super().__init__(*args, **kwargs)
        if reading not in READINGS:
            raise InvalidController(f"reading must be one of {', '.join(READINGS)}")
        if not max_twist > 0.0:
            raise InvalidController(f"max_twist must be positive, got {max_twist}")
        self.max_twist = float(max_twist)
        self.reading = reading
        self.pixel_scale = self.descriptor.pixel_scale(self.intrinsics)

    def camera_twist(self, error: np.ndarray, interaction: np.ndarray) -> np.ndarray:
        direction = np.linalg.pinv(interaction) @ (-error)
        if self.reading == "literal":
            return self.gain * direction
        norm = float(np.linalg.norm(direction))
        if norm == 0.0:
            return np.zeros(6)
        mae_px = float(np.mean(np.abs(self.pixel_scale * error)))
        magnitude = min(self.gain * mae_px, self.max_twist)
        return direction * (magnitude / norm)
