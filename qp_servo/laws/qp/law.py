r"""The QP visual-servo law: the paper's control as a constrained least-squares problem.

Each control step solves, over :math:`\Delta q = T\dot q` (mink's variable),

.. math::

    \min_{\dot q}\ & \| W (L J_c \dot q + \lambda e + \dot e_{target}) \|^2
        + \mu \|\dot q\|^2 + \rho \|\dot q - \dot q_{prev}\|^2 \\
    \text{s.t.}\ & q_{min} + m \le q + T \dot q \le q_{max} - m
        \quad (\text{mink's ConfigurationLimit, with its gain, and a braking bound}) \\
    & |\dot q| \le \dot q_{max} \quad (\text{VelocityLimit}) \\
    & |\dot q - \dot q_{prev}| \le a_{max} T \quad (\text{AccelerationLimit, optional}) \\
    & \text{silhouette inside the image margin} \quad (\text{VisibilityLimit, optional})

with the tasks :class:`FeatureTask`, ``mink.DampingTask`` (:math:`\mu`) and
:class:`SmoothnessTask` (:math:`\rho`), assembled as ``mink.build_ik`` does
(:func:`.problem.assemble`, bit for bit the same problem) on the law's own model of
the robot and solved by a backend (the ``solver`` setting names one,
:mod:`.backends`; or a backend object). With n controlled joints in a model of nv > n
dofs, the other dofs are held (:math:`\Delta q_i = 0`).

Joint guidance (``joint_guidance`` :math:`w_g > 0`, :mod:`.guidance`): a posture task
towards the IK of the goal pose the features estimate, which latches off near the goal.
The tasks and limits are built from the settings and set for each step by
:class:`~.assembly.QPAssembly`; the step's diagnostics are read off its own problem
(:mod:`.diagnostics`).

Failure handling. A backend's solution is used only if it is finite and satisfies
every row :math:`G_i \Delta q \le h_i + \epsilon \max(1, |h_i|)` with
:math:`\epsilon` = :data:`SOLUTION_TOLERANCE` (a backend can report success with a
solution far outside its bounds: DAQP did, at :math:`|\dot q|` = 5e6 rad/s, on an image
with 1e6 px of noise); anything else is a failed solve, and so is a problem that
cannot be formed (the scaled feature task's system singular to machine precision, on
the features of a marker a few micrometres from the camera that 1e7 px of corner noise
gives). A solution within that
tolerance is then clipped to the velocity bounds: its round-off (once 2.8e-5 of a bound
over, from DAQP) is a command a robot driver refuses
(:func:`~qp_servo.robots.driver.check_command`), and the clip moves each
:math:`\dot q_i` towards 0 by at most :math:`\epsilon \max(1, \dot q_{max,i} T) / T`
(5e-5 rad/s at 50 Hz, for any bound under 1/T), which keeps
it inside the joint limits' box (that contains 0 while q is within the limits). A solve that
fails is retried without the visibility limit, then
without the acceleration limit as well (status ``relaxed``: the image margin is a wish,
the acceleration bound a property of the arm, so it goes last); if that fails too, the
law decelerates:
:math:`\dot q = \operatorname{sign}(\dot q_{prev}) \max(|\dot q_{prev}| - a_{max}T, 0)`,
clipped to the velocity bounds and to what the joint limits allow (status
``fallback``, counted as ``solver_failures``). It never raises and never returns NaN.
When the target is lost, the same deceleration brings the arm to rest (status
``lost``). A configuration already past a limit margin is clipped into the margin
for the QP (so the configuration limit stays feasible) and recovers from there.
"""

from __future__ import annotations

import numpy as np

from ...camera import CameraIntrinsics
from ...exceptions import InvalidController
from ...robots import Kinematics
from ...robots.rest_ramp import rest_step
from ...targets.base import FeatureDescriptor
from ..base import Command, Law, LawDiagnostics, Observation
from ..status import LawStatus
from .assembly import QPAssembly
from .backends import QPBackend, make_backend
from .diagnostics import Diagnostics
from .estimators.base import FeatureEstimator
from .estimators.image_estimator import ImageEstimator
from .estimators.image_filter import TargetMotionFilter
from .estimators.point_estimator import PointEstimator
from .estimators.pose_estimator import PoseEstimator
from .estimators.rotation_filter import WorldRotationFilter
from .estimators.world_filter import WorldTargetFilter
from .problem import StepProblem
from .settings import QPSettings

#: Relative slack of a backend's solution over each of its constraint rows (of
#: :math:`\max(1, |h_i|)`, in the row's units: rad or m of :math:`\Delta q`, px)
#: before the solve counts as failed: well above solver round-off, far below a fault.
SOLUTION_TOLERANCE = 1e-6


class QPLaw(Law):
    """Visual servoing as a QP over joint velocities (mink tasks and limits).

    Args:
        kinematics, descriptor, intrinsics, period: As :class:`~qp_servo.laws.base.Law`.
        settings: :class:`~.settings.QPSettings` (gain, weights, limits, estimator;
            default: the ``qp`` preset's). Its ``estimator``: ``image`` filters the
            target's feature velocity in the image (:mod:`.estimators.image_filter`),
            ``world`` its point or pose in the world frame, seen from the current camera
            pose (:mod:`.estimators.point_estimator`, :mod:`.estimators.pose_estimator`;
            descriptors that recover one), ``auto`` the world one where possible.
        backend: A QP backend object (``solve(problem) -> x | None``,
            :class:`~.backends.QPBackend`) used instead of ``settings.solver``: e.g. one
            that records or times every problem, or one that always fails.

    Raises:
        InvalidController: Settings that do not fit the robot or camera: a limit margin
            of half the smallest joint range or more, or below :func:`braking_margin`, a
            visibility margin of half the image or more, ``estimator=world`` on a
            descriptor without a point or pose.
    """

    name = "qp"
    SETTINGS = QPSettings  # Its defaults are the qp preset's: how chosen, presets.py.

    def __init__(
        self,
        kinematics: Kinematics,
        descriptor: FeatureDescriptor,
        intrinsics: CameraIntrinsics,
        period: float,
        settings: QPSettings | None = None,
        backend: QPBackend | None = None,
    ) -> None:
        super().__init__(kinematics, descriptor, intrinsics, period, settings)
        s: QPSettings = self.settings
        if backend is not None:
            make_backend(backend)  # Checks it has a solve() method.
        self.solver = s.solver if backend is None else type(backend).__name__
        limited = _check(s, self.limits, intrinsics, self.period)
        world = descriptor.recovers_point or descriptor.recovers_pose
        self.estimator = s.estimator if s.estimator != "auto" else ("world" if world else "image")
        if self.estimator == "world" and not world:
            raise InvalidController(
                f"--law-option estimator=world needs a descriptor that recovers the target's "
                f"3-D point or pose (e.g. sphere, 2.5d), not {descriptor.name}"
            )
        # The guidance steers clear of joint limits: it is off without any (a free
        # camera's pose coordinates) and without a goal pose to aim at (the corners).
        has_pose = descriptor.goal_in_camera(self.s_star, intrinsics) is not None
        guided = s.joint_guidance > 0 and limited and has_pose
        #: The tasks and limits (:class:`~.assembly.QPAssembly`).
        self.parts = QPAssembly(
            s, kinematics, descriptor, intrinsics, self.period, self._l_star, guided
        )
        self.estimate = self._estimator()
        self._diagnostics = Diagnostics(self.parts)
        solver = s.solver if backend is None else backend
        self._backends = [make_backend(solver) for _ in self.parts.limit_sets]
        self.reset()

    def metadata(self) -> dict[str, object]:
        """The gain and the QP backend."""
        return super().metadata() | {"solver": self.solver}

    def _estimator(self) -> FeatureEstimator:
        """The target-motion estimator of the ``estimator`` setting (:mod:`.estimators`):
        the image filter, or the world filter of the point or pose the features give."""
        s: QPSettings = self.settings
        d, k = self.descriptor, self.intrinsics
        desired = None if self.interaction == "current" else self._l_star
        if self.estimator == "world":
            position = WorldTargetFilter(
                s.target_noise_psd, s.target_model, jump_gate=s.target_jump_gate
            )
            noise = s.assumed_pixel_noise_px
            if d.recovers_point:
                return PointEstimator(
                    self.kinematics, d, k, position, noise, desired, self.interaction
                )
            rotation = WorldRotationFilter(s.target_rotation_psd, jump_gate=s.target_jump_gate)
            return PoseEstimator(
                self.kinematics, d, k, position, rotation, noise, desired, self.interaction
            )
        image_filter = TargetMotionFilter(
            d.size,
            self.period,
            d.pixel_scale(k),
            s.assumed_pixel_noise_px,
            s.target_jerk_px,
            displacement=self.kinematics.displacement,
        )
        return ImageEstimator(self.kinematics, image_filter)

    def reset(self, previous: np.ndarray | None = None) -> None:
        """Forget the feed-forward estimate and the guidance's goal; start from command
        ``previous`` (default rest: see :meth:`Law.reset`)."""
        super().reset(previous)
        if self.parts.guidance is not None:
            self.parts.guidance.reset()
        self.estimate.reset()

    def _decelerate(self, q: np.ndarray) -> np.ndarray:
        """Slow down towards rest within the velocity, acceleration and joint limits: one
        period of the rest ramp (:func:`~qp_servo.robots.rest_ramp.rest_step`) at the
        acceleration bounds (none: at rest at once)."""
        accel = np.inf if self.parts.accel is None else self.parts.accel[self.parts.dofs]
        qdot = rest_step(self.previous, accel, self.period)
        qdot = self.limits.clip_velocity(qdot)
        lo = (self.limits.q_min - q) / self.period
        hi = (self.limits.q_max - q) / self.period
        return np.clip(qdot, np.minimum(lo, 0.0), np.maximum(hi, 0.0))

    def build_problem(self, index: int = 0):
        """The QP of this step with limit set ``index`` (0: all limits; then without the
        visibility limit; then without the acceleration limit too)."""
        return self.parts.problem(index).problem

    def _solve(self, step: StepProblem, index: int) -> np.ndarray | None:
        """The joint velocities (n,) rad/s of a step's QP (limit set ``index``), or None
        if the backend failed or its solution is not finite or not within the
        constraints."""
        problem = step.problem
        x = self._backends[index].solve(problem)
        if x is None or not all(np.isfinite(x).tolist()):
            return None
        if problem.G is not None and problem.h.size:
            # Row by row: the rows mix units (rad or m of the joint boxes, px of the
            # visibility rows), so one slack scaled by the largest |h_i| would let a
            # joint box be crossed by a visibility row's slack.
            slack = SOLUTION_TOLERANCE * np.maximum(1.0, np.abs(problem.h))
            if (problem.G.dot(x) - problem.h > slack).any():  # The method: no wrapper.
                return None
        return (x if self.parts.all_dofs else x[self.parts.dofs]) / self.period

    def _hold(self, q: np.ndarray) -> np.ndarray:
        """The previous command, within the velocity bounds (a :meth:`reset` may start
        from any command) and cut to what the joint limits (with margin) allow."""
        previous = self.limits.clip_velocity(self.previous)
        lo = (self.parts.q_low - q) / self.period
        hi = (self.parts.q_high - q) / self.period
        return np.clip(previous, np.minimum(lo, 0.0), np.maximum(hi, 0.0))

    def compute(self, observation: Observation) -> Command:
        q = np.asarray(observation.q, dtype=float)
        if not observation.new_frame:
            self.previous = self._hold(q)
            return Command(self.previous.copy(), LawStatus.HELD)
        state = self.feature_state(observation.detection, self.estimate.measured_interaction)
        if state is None:
            self.estimate.reset()
            qdot = self._decelerate(q)
            self.previous = qdot
            return Command(qdot, LawStatus.LOST)
        parts = self.parts
        parts.set_configuration(q)
        # The image was taken at q itself unless the loop says otherwise (latency).
        same_q = observation.image_q is None or observation.image_q is observation.q
        image_q = q if same_q else np.asarray(observation.image_q, dtype=float)
        estimate = self.estimate(state, observation, q, None if same_q else image_q)
        state = estimate.state
        if parts.guidance is not None:
            parts.guidance.update(state, parts.weights, image_q, parts.configuration.q)
        visibility = None
        if parts.visibility_limit is not None:
            visibility = self.descriptor.visibility_points(observation.detection, state.depth)
        feedforward = estimate.feedforward if self.settings.feedforward else None
        # ViSP's options on the feedback (laws/gains.py): the gain of this step, and
        # continuous sequencing's e(0) exp(-mu t) taken off the error it acts on.
        parts.feature_task.gain_per_s = self.gain_of(state)
        if self.sequencing is not None:
            parts.feature_task.error_offset = self.sequencing.error_offset(
                observation.time_s, state.error
            )
        parts.set_step(
            state,
            feedforward,
            estimate.camera_jacobian,
            estimate.task_jacobian,
            self.previous,
            visibility,
        )
        status = LawStatus.OK
        qdot = None
        for index in range(len(parts.limit_sets)):
            step = self._problem(index)
            qdot = None if step is None else self._solve(step, index)
            if qdot is not None:
                break
            status = LawStatus.RELAXED
        if qdot is None:
            qdot, status = self._decelerate(q), LawStatus.FALLBACK
        # The solver's round-off over a velocity bound, which _solve's check lets
        # through, clipped: a driver would refuse the command (module docstring). A
        # fallback's deceleration is within the bounds already.
        qdot = self.limits.clip_velocity(qdot)
        self.previous = qdot
        if step is None:  # No problem to read the limits' rows off.
            return Command(
                qdot, status, state, LawDiagnostics(relaxed=self._diagnostics.plans[index][1])
            )
        diagnostics = self._diagnostics(index, step, parts.full(qdot) * self.period)
        return Command(qdot, status, state, diagnostics)

    def _problem(self, index: int) -> StepProblem | None:
        """The step's QP with limit set ``index``, or None when it cannot be formed: the
        scaled feature task's system is singular to machine precision (features of a
        marker a few micrometres from the camera, from 1e7 px of noise)."""
        try:
            return self.parts.problem(index)
        except np.linalg.LinAlgError:
            return None


def braking_margin(settings: QPSettings, limits, period: float) -> float:
    r"""The least joint-limit margin (rad or m) the law accepts: the most a limited
    joint can move past the law's plan when its servo carries out each command up to a
    period late, :math:`\max_i T \min(\dot q_{max,i}, a_i T)`.

    The law's model is kinematic (a command moves q by :math:`T \dot q` at once); a
    joint braking towards its margin gets a last command before rest of at most
    :math:`\min(\dot q_{max}, aT)` (the acceleration bound :math:`a`: the smaller of
    the ``acceleration_limit`` setting and the robot's own, none: unbounded), which a
    period of delay carries :math:`T` times that further. With margin 0, qp and
    qp-image crossed the Puma's joint 1 limit in dynamic runs on ``joint_limit`` by up
    to 0.57 mrad (at 50 Hz this bound is 8 mrad; the default margin is 50 mrad)."""
    n = limits.size
    accel = np.full(
        n, np.inf if settings.acceleration_limit is None else settings.acceleration_limit
    )
    if limits.qddot_max is not None:
        accel = np.minimum(accel, limits.qddot_max)
    limited = np.isfinite(limits.q_min) & np.isfinite(limits.q_max)
    if not limited.any():
        return 0.0
    step = period * np.minimum(limits.qdot_max, accel * period)
    return float(np.max(step[limited]))


def _check(settings: QPSettings, limits, intrinsics: CameraIntrinsics, period: float) -> bool:
    """Refuse margins that leave no room; whether any joint has limits.

    Raises:
        InvalidController: A limit margin of half the smallest joint range or more, or
            below :func:`braking_margin`; a visibility margin of half the image or more.
    """
    s = settings
    limited = np.isfinite(limits.q_min) & np.isfinite(limits.q_max)
    if limited.any():
        half = 0.5 * float(np.min((limits.q_max - limits.q_min)[limited]))
        if s.limit_margin >= half:
            raise InvalidController(
                f"--law-option limit_margin: {s.limit_margin:g} leaves no room between the "
                f"limits of the smallest joint range ({2 * half:g}): use less than {half:g}"
            )
        least = braking_margin(s, limits, period)
        if s.limit_margin < least * (1.0 - 1e-9):  # Round-off of T * a * T.
            raise InvalidController(
                f"--law-option limit_margin: {s.limit_margin:g} rad is below {least:.3g} rad, "
                f"what a joint braking at its bounds moves past the law's plan when its servo "
                f"is a period late (T min(qdot_max, a T), T = {period:g} s): use at least "
                f"{least:.3g}"
            )
    if s.visibility_margin_px is not None:
        half_image = 0.5 * min(intrinsics.width, intrinsics.height)
        if s.visibility_margin_px >= half_image:
            raise InvalidController(
                f"--law-option visibility_margin_px: {s.visibility_margin_px:g} px leaves no "
                f"room in a {intrinsics.width}x{intrinsics.height} image: use less than "
                f"{half_image:g}"
            )
    return bool(limited.any())
