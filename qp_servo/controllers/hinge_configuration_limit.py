r"""mink's configuration limit, for arms of hinge (and slide) joints only, computed
without repeated work.

mink's ``ConfigurationLimit`` asks ``mj_differentiatePos`` for :math:`q_{max} \ominus q`
and :math:`q \ominus q_{min}` and rebuilds its constant :math:`G` every step, because
ball and free joints need it. For hinge and slide joints the difference is a
subtraction, so the same constraint,

.. math::

    \Delta q \le \gamma (q_{max} - m - q), \qquad
    -\Delta q \le \gamma (q - q_{min} - m),

is two vector differences and a cached :math:`G`. The result is identical to mink's
(``tests/test_qp.py`` checks it).
"""

from __future__ import annotations

import mink
import mujoco
import numpy as np


class HingeConfigurationLimit(mink.ConfigurationLimit):
    """``mink.ConfigurationLimit`` (same arguments) for models without ball/free joints."""

    def __init__(self, model: mujoco.MjModel, gain: float = 0.95, min_distance_from_limits=0.0):
        super().__init__(model, gain=gain, min_distance_from_limits=min_distance_from_limits)
        kinds = set(model.jnt_type.tolist())
        if model.nq != model.nv or kinds - {
            mujoco.mjtJoint.mjJNT_HINGE,
            mujoco.mjtJoint.mjJNT_SLIDE,
        }:
            raise mink.LimitDefinitionError(
                "HingeConfigurationLimit supports hinge and slide joints only"
            )
        # With hinge/slide joints only, qpos and dof indices coincide.
        self._upper = self.upper[self.indices].copy()
        self._lower = self.lower[self.indices].copy()
        self._g = np.vstack([self.projection_matrix, -self.projection_matrix])

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float):
        del dt  # Unused, as in mink.
        q = configuration.q[self.indices]
        h = self.gain * np.concatenate([self._upper - q, q - self._lower])
        return mink.Constraint(G=self._g, h=h)
