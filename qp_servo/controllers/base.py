r"""What every control law shares: the observation it gets, the command it returns,
and the feature state it builds from a detection.

A law sees only image-derived features and joint state: the :class:`Observation`
carries the (possibly noisy) detection and the measured joints, never the
simulator's ground truth. Laws keep their own kinematic copy of the arm model to
evaluate the camera Jacobian at the measured q.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import mujoco
import numpy as np

from ..arm import ArmLimits, camera_jacobian
from ..camera import CameraIntrinsics
from ..exceptions import GeometryError, InvalidController
from ..features import Descriptor

#: Interaction-matrix choices (ViSP's vpServo names): at the current features and
#: estimated depth, or at the desired features and depth Z*.
INTERACTION_CHOICES = ("current", "desired")


@dataclass(frozen=True)
class Observation:
    """What a law is given at a control step.

    Attributes:
        time_s: Time of the image in s.
        q: Measured joint positions (6,) rad.
        qdot: Measured joint velocities (6,) rad/s.
        detection: The sphere detection (after any added pixel noise), or None.
    """

    time_s: float
    q: np.ndarray
    qdot: np.ndarray
    detection: object | None


@dataclass(frozen=True)
class Command:
    """A law's output: joint velocity command (6,) rad/s and a status word.

    Status: ``ok``; ``lost`` (no usable features this step); ``fallback`` (the QP
    failed and the safe deceleration was used).
    """

    qdot: np.ndarray
    status: str = "ok"


@dataclass(frozen=True)
class FeatureState:
    """Features of one step: s, s*, e = s - s*, L (k x 6), and the depth Z (m)."""

    s: np.ndarray
    s_star: np.ndarray
    error: np.ndarray
    interaction: np.ndarray
    depth: float


class Controller(abc.ABC):
    """Base of the control laws.

    Args:
        model: The arm's MuJoCo model (a private kinematic copy is used).
        descriptor: The feature descriptor.
        intrinsics: The eye camera.
        limits: The arm's joint limits and velocity bounds.
        gain: lambda in 1/s: the ideal closed loop is de/dt = -lambda e.
        interaction: ``current`` or ``desired`` interaction matrix.
        period: Control period T in s.
    """

    law: str = ""

    def __init__(
        self,
        model: mujoco.MjModel,
        descriptor: Descriptor,
        intrinsics: CameraIntrinsics,
        limits: ArmLimits,
        gain: float,
        interaction: str = "current",
        period: float = 0.02,
    ) -> None:
        if not np.isfinite(gain) or gain <= 0.0:
            raise InvalidController(f"gain must be a positive number, got {gain}")
        if interaction not in INTERACTION_CHOICES:
            raise InvalidController(
                f"interaction must be one of {', '.join(INTERACTION_CHOICES)}, got {interaction!r}"
            )
        if not period > 0.0:
            raise InvalidController(f"control period must be positive, got {period}")
        self.period = float(period)
        self.model = model
        self.data = mujoco.MjData(model)
        self.descriptor = descriptor
        self.intrinsics = intrinsics
        self.limits = limits
        self.gain = float(gain)
        self.interaction = interaction
        self.s_star = descriptor.desired(intrinsics)
        self._l_star = descriptor.interaction_matrix(
            self.s_star, descriptor.desired_depth, intrinsics
        )

    def reset(self) -> None:  # noqa: B027 (optional hook: stateless laws keep it empty)
        """Forget any state carried between steps."""

    def feature_state(self, detection) -> FeatureState | None:
        """Features, error and interaction matrix of a detection; None if unusable.

        A detection cut by the image border (``truncated``) is treated as lost: its
        silhouette points and moments are not trustworthy.
        """
        if detection is None or detection.truncated:
            return None
        try:
            s, depth = self.descriptor.measure(detection.ellipse, self.intrinsics)
        except GeometryError:
            return None
        if self.interaction == "desired":
            lmat = self._l_star
        else:
            lmat = self.descriptor.interaction_matrix(s, depth, self.intrinsics)
        return FeatureState(s, self.s_star, s - self.s_star, lmat, depth)

    def camera_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Camera-twist Jacobian (6 x 6, optical frame) at joint positions q."""
        self.data.qpos[:] = q
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)
        return camera_jacobian(self.model, self.data)

    @abc.abstractmethod
    def compute(self, observation: Observation) -> Command:
        """The joint velocity command for this step."""
