r"""mink's configuration limit for the controlled hinge and slide joints, computed
without repeated work.

mink's ``ConfigurationLimit`` asks ``mj_differentiatePos`` for :math:`q_{max} \ominus q`
and :math:`q \ominus q_{min}` and rebuilds its constant :math:`G` every step, because
ball and free joints need it. For hinge and slide joints the difference is a
subtraction, so the same constraint,

.. math::

    \Delta q \le \gamma (q_{max} - m - q), \qquad
    -\Delta q \le \gamma (q - q_{min} - m),

is two vector differences and a cached :math:`G`, over the limited controlled joints
only. On a model of hinge joints only the result is identical to mink's
(``tests/test_qp.py`` checks it).

With an acceleration bound :math:`a` (rad/s²) the limit also keeps the arm able to stop
in time: a joint d (rad) from its margin moves at most :math:`v_b(d)`, the speed from
which one step of motion plus braking at :math:`a` ends at the margin,

.. math::

    T v_b + \frac{v_b^2}{2a} = d \iff v_b = -aT + \sqrt{a^2T^2 + 2ad},
    \qquad \Delta q \le T v_b(d_{max}), \quad -\Delta q \le T v_b(d_{min}).

Without it a fast joint meets the margin with a velocity only an infinite deceleration
removes, and the acceleration limit must be dropped for that step. The bound is
recursively feasible with the acceleration limit: from
:math:`v_k \le v_b(d_k)`, :math:`v_k - aT \le v_b(d_k - T v_k)` (expand both sides).
"""

from __future__ import annotations

import mink
import mujoco
import numpy as np

from ....robots import Kinematics


class HingeConfigurationLimit(mink.Limit):
    """``mink.ConfigurationLimit`` over the limited controlled joints of ``kinematics``.

    Args:
        kinematics: The law's robot (its model, controlled joints and their limits).
        gain: :math:`\\gamma` in (0, 1], as mink's.
        min_distance_from_limits: The margin m (rad or m).
        acceleration: The braking bound a per controlled joint (rad/s², scalar or
            (n,)); None: no braking bound, mink's limit exactly.
    """

    def __init__(
        self,
        kinematics: Kinematics,
        gain: float = 0.95,
        min_distance_from_limits=0.0,
        acceleration: float | np.ndarray | None = None,
    ):
        if not 0.0 < gain <= 1.0:
            raise mink.LimitDefinitionError("configuration limit gain must be in (0, 1]")
        model = kinematics.model
        ids = [model.joint(name).id for name in kinematics.joint_names]
        kinds = {int(model.jnt_type[j]) for j in ids}
        if kinds - {mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE}:
            raise mink.LimitDefinitionError(
                "HingeConfigurationLimit supports hinge and slide joints only"
            )
        limits = kinematics.limits
        limited = np.isfinite(limits.q_min) & np.isfinite(limits.q_max)
        self.gain = float(gain)
        self._qpos = kinematics.qpos_indices[limited]
        margin = float(min_distance_from_limits)
        self._upper = limits.q_max[limited] - margin
        self._lower = limits.q_min[limited] + margin
        # The distances (q_max - m - q, q - q_min - m) as one operation on (q, q):
        # bounds + signs * (q, q), with bounds (q_max - m, -(q_min + m)) and signs (-1, +1).
        # Bit for bit the two subtractions (negation is exact; a - b = a + (-b)).
        self._qpos_twice = np.concatenate([self._qpos, self._qpos])
        self._bounds = np.concatenate([self._upper, -self._lower])
        self._signs = np.concatenate([-np.ones(len(self._qpos)), np.ones(len(self._qpos))])
        projection = np.eye(model.nv)[kinematics.dof_indices[limited]]
        self._g = np.vstack([projection, -projection])
        self._braking = None
        self._braking_terms: tuple[float, np.ndarray, np.ndarray, np.ndarray] | None = None
        if acceleration is not None:
            accel = np.broadcast_to(np.asarray(acceleration, float), limited.shape)[limited]
            if np.any(accel <= 0.0):
                raise mink.LimitDefinitionError("braking accelerations must be positive")
            self._braking = np.concatenate([accel, accel])

    @property
    def active(self) -> bool:
        """Whether any controlled joint is limited."""
        return len(self._qpos) > 0

    def _braking_constants(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """-a T, (a T)^2 and 2 a of the braking bound, computed once per period."""
        terms = self._braking_terms
        if terms is None or terms[0] != dt:
            a = self._braking
            terms = (dt, -a * dt, (a * dt) ** 2, 2.0 * a)
            self._braking_terms = terms
        return terms[1], terms[2], terms[3]

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float):
        if not self.active:
            return mink.Constraint()
        distance = self._bounds + self._signs * configuration.data.qpos[self._qpos_twice]
        h = self.gain * distance
        if self._braking is not None:
            # v_b = -a T + sqrt((a T)^2 + 2 a max(d, 0)), in place on one buffer.
            minus_at, at_squared, two_a = self._braking_constants(dt)
            v_b = np.maximum(distance, 0.0)
            np.multiply(two_a, v_b, out=v_b)
            np.add(at_squared, v_b, out=v_b)
            np.sqrt(v_b, out=v_b)
            np.add(minus_at, v_b, out=v_b)
            np.multiply(dt, v_b, out=v_b)
            np.minimum(h, v_b, out=h)
        return mink.Constraint(G=self._g, h=h)
