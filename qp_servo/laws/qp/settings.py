"""The QP law's settings (:class:`QPSettings`): gain, weights, limits, estimator.

The feature task's residual is in pixels: each coordinate weighted by its
``feature_weights``, ``pixel`` (its
:attr:`~qp_servo.targets.base.FeatureDescriptor.pixel_scale`, times ``depth_weight``
on depth coordinates) or ``twist`` (the image motion, px, of the camera twist that
moves it by one unit, from the desired interaction matrix:
:func:`~qp_servo.laws.qp.tasks.twist_task.twist_feature_weights`). With ``regularisation=joint``
the damping and smoothness are in px per rad of joint step (they depend on the
robot); with ``twist`` they weigh the camera twist in px of image motion
(:mod:`~qp_servo.laws.qp.tasks.twist_task`: dimensionless, the same on every robot),
and ``null_damping`` (px per rad of joint step) takes the motion the camera does not
see. How the defaults were chosen: :mod:`qp_servo.laws.presets`.
"""

from dataclasses import dataclass
from typing import Literal

from ...exceptions import InvalidController
from ..settings import LawSettings, setting
from .backends import available_solvers


@dataclass(frozen=True)
class QPSettings(LawSettings):
    """Settings of :class:`~qp_servo.laws.qp.law.QPLaw` (every field checked on
    construction; see each field's help and range with ``qp-servo list``)."""

    gain: float = setting(4.0, "lambda, 1/s", minimum=0.0, open_minimum=True)
    solver: str = setting("daqp", "QP backend (qp-servo list names them)")
    damping: float = setting(60.0, "sqrt(mu), px per rad of step", minimum=0.0)
    smoothness: float = setting(400.0, "sqrt(rho) on the velocity change, px per rad", minimum=0.0)
    acceleration_limit: float | None = setting(
        20.0,
        "a_max per joint, rad/s^2 (none: only the robot's own bounds, if it declares any)",
        minimum=0.0,
        open_minimum=True,
    )
    visibility_margin_px: float | None = setting(
        20.0, "image margin kept around the target's points, px (none: off)", minimum=0.0
    )
    regularisation: Literal["joint", "twist"] = setting(
        "joint", "damping and smoothness on the joint step (px/rad) or the camera twist (px/px)"
    )
    null_damping: float = setting(
        1.0, "regularisation=twist: joint damping of unseen motion, px per rad", minimum=0.0
    )
    feature_weights: Literal["pixel", "twist"] = setting(
        "pixel", "feature weights: pixel scale, or the image motion of a unit twist"
    )
    task_scaling: bool = setting(
        False, "scale the feedback so the ideal step fits the bounds, keeping its direction"
    )
    joint_guidance: float = setting(
        0.0,
        "weight of a posture task towards the joints that give the goal pose estimated "
        "from the features, px per rad (0: off; off too without joint limits or a pose)",
        minimum=0.0,
    )
    joint_guidance_until_px: float = setting(
        10.0,
        "weighted feature error, px, at which the guidance stops until the law is reset "
        "(full weight from twice it, fading in between)",
        minimum=0.0,
        open_minimum=True,
    )
    feedforward: bool = setting(True, "feed the target's estimated motion forward")
    limit_margin: float = setting(
        0.05, "joint-limit margin, rad (>= T min(qdot_max, aT), < half least range)", minimum=0.0
    )
    assumed_pixel_noise_px: float = setting(
        0.5, "pixel noise the estimators assume, px", minimum=0.0, open_minimum=True
    )
    target_jerk_px: float = setting(
        200.0, "image filter: target image jerk, px/s^2.5", minimum=0.0, open_minimum=True
    )
    depth_weight: float = setting(
        8.0, "factor on the depth coordinates' weight", minimum=0.0, open_minimum=True
    )
    estimator: Literal["auto", "image", "world"] = setting(
        "auto", "target motion: image filter, world filter, or world where possible"
    )
    target_noise_psd: float = setting(
        0.01,
        "world filter: white-noise density (m^2/s^3 or m^2/s^5)",
        minimum=0.0,
        open_minimum=True,
    )
    target_model: Literal[1, 2] = setting(
        2, "world filter: 1 constant velocity, 2 constant acceleration"
    )
    target_rotation_psd: float = setting(
        1e-4,
        "world filter of a pose: the orientation's random-walk density, rad^2/s",
        minimum=0.0,
        open_minimum=True,
    )
    target_jump_gate: float | None = setting(
        1000.0,
        "world filter: restart above this innovation NIS (none: never)",
        minimum=0.0,
        open_minimum=True,
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.solver not in available_solvers():
            raise InvalidController(
                f"--law-option solver: unknown or uninstalled solver {self.solver!r} "
                f"(choose from: {', '.join(available_solvers())})"
            )
