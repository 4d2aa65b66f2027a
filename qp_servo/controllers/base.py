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
        time_s: Time at which the image was taken, in s.
        q: Measured joint positions now (6,) rad: the command acts from here.
        qdot: Measured joint velocities now (6,) rad/s.
        detection: The sphere detection in that image (after any added pixel noise),
            or None if the image shows no usable sphere.
        new_frame: False when no new image arrived this step (a dropped frame, or the
            first steps of a delayed camera): the law holds its command.
        image_q: Joint positions when the image was taken (None: the same as ``q``).
            With camera latency they differ; the feed-forward pairs features with them.
        now_s: The time now, when the command is computed (None: ``time_s``).
    """

    time_s: float
    q: np.ndarray
    qdot: np.ndarray
    detection: object | None
    new_frame: bool = True
    image_q: np.ndarray | None = None
    now_s: float | None = None


@dataclass(frozen=True)
class Command:
    """A law's output: joint velocity command (6,) rad/s and a status word.

    Status: ``ok``; ``held`` (no new frame: the previous command is held); ``lost``
    (a frame without usable features); ``relaxed`` (the QP was solved without its
    visibility and acceleration limits); ``fallback`` (the QP failed and the safe
    deceleration was used).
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
        self.previous = np.zeros(model.nv)  # The last command, held on a missing frame.

    def reset(self) -> None:
        """Forget any state carried between steps."""
        self.previous = np.zeros(self.model.nv)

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


class TwistLaw(Controller):
    r"""A law that commands a camera twist :math:`\xi` and resolves it exactly:
    :math:`\dot q = J_c(q)^+ \xi` (the paper's eqs. 5 and 6). With no usable
    features it commands zero velocity (the servos then brake the arm); with no new
    frame it holds its last command."""

    @abc.abstractmethod
    def camera_twist(self, error: np.ndarray, interaction: np.ndarray) -> np.ndarray:
        """The camera twist (v, w) in the optical frame, m/s and rad/s."""

    def compute(self, observation: Observation) -> Command:
        if not observation.new_frame:
            return Command(self.previous.copy(), "held")  # Zero-order hold.
        state = self.feature_state(observation.detection)
        if state is None:
            self.previous = np.zeros(self.model.nv)
            return Command(self.previous.copy(), "lost")
        twist = self.camera_twist(state.error, state.interaction)
        self.previous = np.linalg.pinv(self.camera_jacobian(observation.q)) @ twist
        return Command(self.previous.copy(), "ok")
