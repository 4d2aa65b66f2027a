"""Joint position limits and velocity bounds of the controlled joints."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import SceneError

#: Relative tolerance of a velocity bound: a command is over it beyond
#: ``qdot_max * (1 + VELOCITY_TOLERANCE)`` (a solver's round-off is not a violation).
VELOCITY_TOLERANCE = 1e-6


@dataclass(frozen=True)
class ArmLimits:
    """Limits of n controlled joints, each array of shape (n,).

    Attributes:
        q_min, q_max: Position limits (rad for hinges, m for slides); +-inf where a
            joint is unlimited.
        qdot_max: Velocity bounds (rad/s or m/s), positive. The QP enforces them; the
            paper's laws, which have none, are only *measured* against them.
        qddot_max: Acceleration bounds (rad/s² or m/s²) the robot declares, or None
            (the QP then uses its ``acceleration_limit`` setting alone).
    """

    q_min: np.ndarray
    q_max: np.ndarray
    qdot_max: np.ndarray
    qddot_max: np.ndarray | None = None

    def __post_init__(self) -> None:
        shapes = {np.shape(self.q_min), np.shape(self.q_max), np.shape(self.qdot_max)}
        if len(shapes) != 1 or len(next(iter(shapes))) != 1:
            raise SceneError(f"limits must be three vectors of one length, got shapes {shapes}")
        if np.any(~(np.asarray(self.qdot_max) > 0.0)) or not np.all(np.isfinite(self.qdot_max)):
            raise SceneError(f"velocity bounds must be positive and finite, got {self.qdot_max}")
        if np.any(np.asarray(self.q_min) > np.asarray(self.q_max)):
            raise SceneError("a joint's lower limit exceeds its upper limit")
        if self.qddot_max is not None:
            a = np.asarray(self.qddot_max, dtype=float)
            if a.shape != np.shape(self.qdot_max) or not np.all(np.isfinite(a) & (a > 0.0)):
                raise SceneError(
                    f"acceleration bounds must be one positive number per joint, got {a}"
                )

    @property
    def size(self) -> int:
        """Number of controlled joints n."""
        return len(self.qdot_max)

    def position_violation(self, q: np.ndarray, tol: float = 1e-9) -> bool:
        """Whether q lies outside [q_min, q_max] by more than ``tol``."""
        return bool(np.any(q < self.q_min - tol) or np.any(q > self.q_max + tol))

    def clip_velocity(self, qdot: np.ndarray) -> np.ndarray:
        r"""``qdot`` (n,) with each entry clipped to :math:`[-\dot q_{max,i}, \dot q_{max,i}]`
        (a new array; np.clip's min(max()), without its wrapper: this is on the control
        step's path)."""
        return np.minimum(np.maximum(qdot, -self.qdot_max), self.qdot_max)

    def velocity_violation(self, qdot: np.ndarray, tol: float = VELOCITY_TOLERANCE) -> bool:
        """Whether any |qdot_i| exceeds its bound by more than ``tol`` (relative), or is
        not a number (NaN compares false with any bound: it is not within it)."""
        return bool(np.any(~(np.abs(qdot) <= self.qdot_max * (1.0 + tol))))
