r"""The paper's resolved-rates law (eq. 6), in the reading of docs/conventions.md (erratum 4).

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

from .base import TwistLaw
from .settings import ResolvedRatesSettings


class ResolvedRatesLaw(TwistLaw):
    """Eq. 6: direction from eq. 5, magnitude from the feature error.

    Settings (:class:`~qp_servo.laws.settings.ResolvedRatesSettings`): ``gain``
    :math:`k_{rr}` in twist units per unit of MAE (per px) and per s, ``max_twist``
    :math:`\\xi_{max}`, the cap on the twist norm, ``reading`` ``design`` (default) or
    ``literal``; other arguments as :class:`~qp_servo.laws.base.Law`.
    """

    name = "resolved_rates"
    SETTINGS = ResolvedRatesSettings  # k_rr = 0.004 per px of MAE: how chosen, presets.py.

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.max_twist = float(self.settings.max_twist)
        self.reading = self.settings.reading
        self.pixel_scale = self.descriptor.pixel_scale(self.intrinsics)

    def camera_twist(
        self, error: np.ndarray, interaction: np.ndarray, gain: float | None = None
    ) -> np.ndarray:
        gain = self.gain if gain is None else gain
        direction = np.linalg.pinv(interaction) @ (-error)
        if self.reading == "literal":
            return gain * direction
        norm = float(np.linalg.norm(direction))
        if norm == 0.0:
            return np.zeros(6)
        mae_px = float(np.mean(np.abs(self.pixel_scale * error)))
        magnitude = min(gain * mae_px, self.max_twist)
        return direction * (magnitude / norm)
