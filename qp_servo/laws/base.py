r"""What every control law shares: the observation it gets, the command it returns,
and the feature state it builds from a detection.

A law sees only image-derived features and joint state: the :class:`Observation`
carries the (possibly noisy) detection and the measured joints, never the
simulator's ground truth. The robot reaches a law as its
:class:`~qp_servo.robots.Kinematics`: the controlled joints, their limits and the
camera Jacobian :math:`J_c(q)` on the law's own copy of the robot.

Use a law in your own loop::

    law = PseudoInverseLaw(scene.kinematics(), scene.target.descriptor("sphere"), K, period)
    command = law.compute(Observation(time_s=t, q=q, qdot=qdot, detection=det))
    command.qdot, command.status, command.features
"""

from __future__ import annotations

import abc
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..camera import CameraIntrinsics
from ..exceptions import GeometryError, InvalidController
from ..robots import Kinematics
from ..targets.base import Detection, FeatureDescriptor
from .gains import Sequencing, chosen_interaction
from .settings import LawSettings, settings_of
from .status import LawStatus


@dataclass(frozen=True)
class Observation:
    """What a law is given at a control step.

    Attributes:
        time_s: Time at which the image was taken, in s.
        q: Measured joint positions now (n,): the command acts from here.
        qdot: Measured joint velocities now (n,).
        detection: The detection in that image (after any added pixel noise), or None
            if the image shows no usable target.
        new_frame: False when no new image arrived this step (a dropped frame, or the
            first steps of a delayed camera): the law holds its command.
        image_q: Joint positions when the image was taken (None: the same as ``q``).
            With camera latency they differ; the feed-forward pairs features with them.
        now_s: The time now, when the command is computed (None: ``time_s``).
    """

    time_s: float
    q: np.ndarray
    qdot: np.ndarray
    detection: Detection | None
    new_frame: bool = True
    image_q: np.ndarray | None = None
    now_s: float | None = None


@dataclass(frozen=True)
class FeatureState:
    """Features of one step: s, s*, e = s - s*, L (k x 6), and the depth Z (m).
    ``measured``: s is this step's measurement (False: an estimate, e.g. the QP's
    world-filtered target seen from the camera now)."""

    s: np.ndarray
    s_star: np.ndarray
    error: np.ndarray
    interaction: np.ndarray
    depth: float
    measured: bool = True


#: The limits a law's :class:`LawDiagnostics` may name, in the order they are drawn.
LIMIT_NAMES = ("position", "velocity", "acceleration", "visibility")


@dataclass(frozen=True)
class LawDiagnostics:
    """What held a law's command this step: its constraints at the solution (the QP's
    internals; laws without constraints give none).

    Attributes:
        active: Rows of each limit (:data:`LIMIT_NAMES`) that the command meets within
            the solver's tolerance, e.g. ``{"velocity": 2}``; limits with no active
            row are left out.
        visibility_margin_px: Distance from the kept image point nearest its margin
            line to that line, px, at the image the law was given (negative: past
            it); NaN without a visibility limit.
        relaxed: The limits dropped to solve this step (visibility, then
            acceleration); empty when the full problem was solved.
    """

    active: Mapping[str, int] = field(default_factory=dict)
    visibility_margin_px: float = math.nan
    relaxed: tuple[str, ...] = ()


@dataclass(frozen=True)
class Command:
    """A law's output: the joint velocity command (n,), its status, the features it
    used (None when it had none: a held or lost step) and, for a law with
    constraints, what held the command (:class:`LawDiagnostics`)."""

    qdot: np.ndarray
    status: LawStatus = LawStatus.OK
    features: FeatureState | None = None
    diagnostics: LawDiagnostics | None = None


class Law(abc.ABC):
    """Base of the control laws.

    Args:
        kinematics: The robot as the law sees it (joints, limits, camera Jacobian).
        descriptor: The feature descriptor.
        intrinsics: The eye camera.
        period: Control period T in s (the camera's frame period).
        settings: The law's settings (:attr:`SETTINGS`, a frozen dataclass); None: its
            defaults, which are its preset's.

    Raises:
        InvalidController: A non-positive period, settings of another law, or a rate
            gain with lambda T >= 2 (:meth:`~qp_servo.laws.settings.LawSettings.check_gain`).
    """

    #: The law's name (the ``law`` column of the metrics: pinv, resolved_rates, qp).
    name: str = ""
    #: The settings class of the law.
    SETTINGS: type[LawSettings] = LawSettings

    def __init__(
        self,
        kinematics: Kinematics,
        descriptor: FeatureDescriptor,
        intrinsics: CameraIntrinsics,
        period: float,
        settings: LawSettings | None = None,
    ) -> None:
        if not (isinstance(period, int | float) and math.isfinite(period) and period > 0.0):
            raise InvalidController(f"control period must be a positive number, got {period!r}")
        settings = settings_of(settings, self.SETTINGS)
        settings.check_gain(float(period))
        self.settings = settings
        self.period = float(period)
        self.kinematics = kinematics
        self.limits = kinematics.limits
        self.descriptor = descriptor
        self.intrinsics = intrinsics
        self.gain = float(settings.gain)
        self.adaptive_gain = settings.adaptive()
        self.interaction = settings.interaction
        self.sequencing = Sequencing(settings.sequencing_mu) if settings.sequencing_mu else None
        self.s_star = descriptor.desired(intrinsics)
        self._l_star = descriptor.interaction_matrix(
            self.s_star, descriptor.desired_depth, intrinsics
        )
        self.previous = np.zeros(kinematics.size)  # The last command, held on a missing frame.

    def metadata(self) -> dict[str, object]:
        """What a run's metrics record of the law: its gain (and, for some laws, more)."""
        return {"gain": self.gain}

    def reset(self, previous: np.ndarray | None = None) -> None:
        """Forget any state carried between steps.

        Args:
            previous: The command the robot is executing when the law takes over
                (n,); default rest. It is held on a missing frame, and the QP's
                smoothness and acceleration limit start from it.
        """
        n = self.kinematics.size
        if self.sequencing is not None:
            self.sequencing.reset()
        self.previous = np.zeros(n) if previous is None else np.array(previous, dtype=float)
        if self.previous.shape != (n,):
            raise InvalidController(f"previous command must have {n} values")

    def feature_state(self, detection, interaction: bool = True) -> FeatureState | None:
        """Features, error and interaction matrix of a detection; None if unusable.

        A detection the descriptor cannot use (none, or cut by the image border: its
        silhouette points and moments are not trustworthy) gives None. With
        ``interaction=False`` the state's matrix is left empty (0 x 6), for a law that
        evaluates L elsewhere (the QP's world estimator, at the predicted features).
        """
        if detection is None:
            return None
        try:
            measured = self.descriptor.measure(detection, self.intrinsics)
        except GeometryError:
            return None
        if measured is None:
            return None
        s, depth = measured
        if not interaction:
            lmat = np.empty((0, 6))
        else:
            lmat = chosen_interaction(
                self.interaction,
                self._l_star,
                lambda: self.descriptor.interaction_matrix(s, depth, self.intrinsics),
            )
        return FeatureState(s, self.s_star, s - self.s_star, lmat, depth)

    def camera_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Camera-twist Jacobian (6 x n, optical frame) at joint positions q."""
        return self.kinematics.camera_jacobian(q)

    def gain_of(self, state: FeatureState) -> float:
        r"""This step's gain: the constant ``gain``, or the adaptive gain at
        :math:`x = \|L^+ e\|_\infty` (:mod:`~qp_servo.laws.gains`)."""
        if self.adaptive_gain is None:
            return self.gain
        return self.adaptive_gain.of_error(state.error, state.interaction)

    @abc.abstractmethod
    def compute(self, observation: Observation) -> Command:
        """The joint velocity command for this step."""


class TwistLaw(Law):
    r"""A law that commands a camera twist :math:`\xi` and resolves it exactly:
    :math:`\dot q = J_c(q)^+ \xi` (the paper's eqs. 5 and 6). With no usable
    features it commands zero velocity (the servos then brake the arm); with no new
    frame it holds its last command."""

    @abc.abstractmethod
    def camera_twist(
        self, error: np.ndarray, interaction: np.ndarray, gain: float | None = None
    ) -> np.ndarray:
        """The camera twist (v, w) in the optical frame, m/s and rad/s, at ``gain``
        (None: the law's constant gain)."""

    def compute(self, observation: Observation) -> Command:
        if not observation.new_frame:
            return Command(self.previous.copy(), LawStatus.HELD)  # Zero-order hold.
        state = self.feature_state(observation.detection)
        if state is None:
            self.previous = np.zeros(self.kinematics.size)
            return Command(self.previous.copy(), LawStatus.LOST)
        gain = self.gain_of(state)
        twist = self.camera_twist(state.error, state.interaction, gain)
        jacobian_pinv = np.linalg.pinv(self.camera_jacobian(observation.q))
        self.previous = jacobian_pinv @ twist
        if self.sequencing is not None:  # Continuous sequencing: start from zero.
            self.previous = self.previous - self.sequencing.term(
                observation.time_s,
                state.error,
                state.interaction,
                jacobian_pinv,
                lambda e, lmat: self.camera_twist(e, lmat, gain),
            )
        return Command(self.previous.copy(), LawStatus.OK, state)
