r"""The target's 3-D point filtered in the world frame, seen from the camera now.

Each frame's point :math:`P_c` (the descriptor's :meth:`target_point`, e.g. the sphere
centre) goes to the world with the camera's pose when the image was taken (the
encoders give it exactly), :math:`P_w = {}^wR_c P_c + {}^wp_c`, into
:class:`.world_filter.WorldTargetFilter` with its covariance rotated alike. The law
servoes on the filtered point predicted to now and seen from the current camera,
:math:`s = s(\,{}^wR_c^T (\hat P_w - {}^wp_c))`, with L evaluated there, and feeds
forward the features' rate under the point's filtered velocity (the features are
linear in the point, :meth:`features_of_point`). Ego-motion carries no filter lag, so
the noise can be filtered harder than in the image.
"""

from __future__ import annotations

import numpy as np

from ....camera import CameraIntrinsics
from ....robots import Kinematics
from ....targets.base import FeatureDescriptor
from ...base import FeatureState, Observation
from ...gains import chosen_interaction
from .base import Estimate, FeatureEstimator
from .world_filter import WorldTargetFilter


class PointEstimator(FeatureEstimator):
    """The world-filtered target point as features (module docstring).

    Args:
        kinematics: The law's robot (camera poses and :math:`J_c`).
        descriptor: A descriptor that recovers a point (``recovers_point``).
        intrinsics: The law's camera.
        point_filter: The world-frame filter of the point.
        pixel_noise_px: The detections' assumed noise (the measurement covariance).
        desired_interaction: L at the goal (None: L(s) alone, the law's
            ``interaction = current``).
        interaction: With ``desired_interaction``: ``desired`` (L*) or ``mean``
            ((L(s) + L*)/2) (:func:`~qp_servo.laws.gains.chosen_interaction`).
    """

    measured_interaction = False

    def __init__(
        self,
        kinematics: Kinematics,
        descriptor: FeatureDescriptor,
        intrinsics: CameraIntrinsics,
        point_filter: WorldTargetFilter,
        pixel_noise_px: float,
        desired_interaction: np.ndarray | None = None,
        interaction: str = "desired",
    ) -> None:
        self.kinematics = kinematics
        self.descriptor = descriptor
        self.intrinsics = intrinsics
        self.filter = point_filter
        self.pixel_noise_px = float(pixel_noise_px)
        self.desired_interaction = desired_interaction
        self.interaction = interaction

    def reset(self) -> None:
        self.filter.reset()

    def __call__(
        self,
        state: FeatureState,
        observation: Observation,
        q: np.ndarray,
        image_q: np.ndarray | None,
    ) -> Estimate:
        d = self.descriptor
        # J_c and the camera pose from one forward-kinematics pass.
        rot_now, pos_now, camera_jacobian = self.kinematics.camera_pose_and_jacobian(q)
        rot, pos = (rot_now, pos_now) if image_q is None else self.kinematics.camera_pose(image_q)
        # Products as ndarray.dot: the BLAS calls of @, without the ufunc set-up.
        measured = rot.dot(d.target_point(state.s)) + pos
        cov_c = d.point_covariance(state.depth, self.intrinsics, self.pixel_noise_px)
        self.filter.update(measured, rot.dot(cov_c).dot(rot.T), observation.time_s)
        now = observation.time_s if observation.now_s is None else observation.now_s
        point, velocity = self.filter.predict(now)
        p0 = rot_now.T.dot(point - pos_now)
        s = d.features_of_point(p0)
        depth = float(p0[2])
        if self.desired_interaction is None:
            lmat = d.interaction_matrix(s, depth, self.intrinsics)
        else:
            lmat = chosen_interaction(
                self.interaction,
                self.desired_interaction,
                lambda: d.interaction_matrix(s, depth, self.intrinsics),
            )
        estimate = FeatureState(s, state.s_star, s - state.s_star, lmat, depth, measured=False)
        feedforward = d.features_of_point(rot_now.T.dot(velocity))
        return Estimate(estimate, feedforward, camera_jacobian, lmat.dot(camera_jacobian))
