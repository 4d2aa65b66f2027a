r"""The target's whole pose filtered in the world frame, seen from the camera now.

For features that determine the target's pose (a marker's ``pose``, ``pose-camera``
and ``2.5d``: ``recovers_pose``). Each frame's pose in the camera,
:math:`({}^cR_o, {}^ct_o)` (:meth:`~qp_servo.targets.base.FeatureDescriptor.target_pose`),
goes to the world with the camera's pose when the image was taken (the encoders give
it exactly): :math:`{}^wR_o = {}^wR_c\,{}^cR_o`, :math:`{}^wt_o = {}^wR_c\,{}^ct_o +
{}^wp_c`. Its centre goes into :class:`.world_filter.WorldTargetFilter` and its
orientation into :class:`.rotation_filter.WorldRotationFilter`, each with its block of
the pose estimate's covariance for corners with the assumed pixel noise
(:meth:`~qp_servo.targets.base.FeatureDescriptor.pose_covariance`), rotated to the
world. The cross-covariance of rotation and translation is left out: at the goal a
tilt about an image axis and the translation along the other are correlated (-0.71),
since a tilt shifts the corners' mean as much as it keystones them, but the
translation it trades against is a²/Z* = 3 mm per rad of tilt, 0.02 mm at the tilts'
noise here.

Why: the four corners tell a tilt of the marker about an image axis only through
perspective, about :math:`f a^2/Z^2` px per rad (1.6 px/rad for a 0.1 m marker at
0.8 m, :func:`~qp_servo.targets.marker.pose.pose_covariance`), so corner noise of
0.02 px is several mrad of tilt in each frame's :math:`\theta u`. A law that servoes on
each frame's pose turns that into camera motion at its gain: the wrist buzzes while
the image barely changes (docs/qp.md). The filter knows each direction's noise from
the covariance, averages the tilt over many frames and the well-measured directions
over few; the camera's own motion is exact, so it carries no filter lag.

The law then servoes on the filtered pose predicted to now and seen from the current
camera, :math:`s = s({}^wR_c^T\,{}^wR_o,\ {}^wR_c^T({}^wt_o - {}^wp_c))`
(:meth:`~qp_servo.targets.base.FeatureDescriptor.features_of_pose`), with L there, and
feeds forward the features' rate under the target's filtered motion: a target moving
at :math:`v_t` with angular velocity :math:`\omega_t` (camera frame, about its centre
:math:`t_o`) moves the features as the camera twist
:math:`\xi_{eq} = (-v_t + \omega_t \times t_o,\ -\omega_t)` would, so
:math:`\dot s_{target} = L\,\xi_{eq}` (every point :math:`P` of the target moves by
:math:`v_t + \omega_t \times (P - t_o)`; a camera twist moves it by
:math:`-v - \omega \times P`).
"""

from __future__ import annotations

import numpy as np

from ....camera import CameraIntrinsics
from ....robots import Kinematics
from ....targets.base import FeatureDescriptor
from ...base import FeatureState, Observation
from ...gains import chosen_interaction
from .base import Estimate, FeatureEstimator
from .rotation_filter import WorldRotationFilter
from .world_filter import WorldTargetFilter


class PoseEstimator(FeatureEstimator):
    """The world-filtered target pose as features (module docstring).

    Args:
        kinematics: The law's robot (camera poses and :math:`J_c`).
        descriptor: A descriptor that recovers a pose (``recovers_pose``).
        intrinsics: The law's camera.
        position_filter: The world-frame filter of the target's centre.
        rotation_filter: The world-frame filter of its orientation.
        pixel_noise_px: The corners' assumed noise (the measurement covariance), px.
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
        position_filter: WorldTargetFilter,
        rotation_filter: WorldRotationFilter,
        pixel_noise_px: float,
        desired_interaction: np.ndarray | None = None,
        interaction: str = "desired",
    ) -> None:
        self.kinematics = kinematics
        self.descriptor = descriptor
        self.intrinsics = intrinsics
        self.position_filter = position_filter
        self.rotation_filter = rotation_filter
        self.pixel_noise_px = float(pixel_noise_px)
        self.desired_interaction = desired_interaction
        self.interaction = interaction

    def reset(self) -> None:
        self.position_filter.reset()
        self.rotation_filter.reset()

    def __call__(
        self,
        state: FeatureState,
        observation: Observation,
        q: np.ndarray,
        image_q: np.ndarray | None,
    ) -> Estimate:
        d, k = self.descriptor, self.intrinsics
        rot_now, pos_now, camera_jacobian = self.kinematics.camera_pose_and_jacobian(q)
        rot, pos = (rot_now, pos_now) if image_q is None else self.kinematics.camera_pose(image_q)
        rotation_c, centre_c = d.target_pose(state.s, k)
        cov = d.pose_covariance(rotation_c, centre_c, k, self.pixel_noise_px)
        self.rotation_filter.update(
            rot.dot(rotation_c), rot.dot(cov[:3, :3]).dot(rot.T), observation.time_s
        )
        self.position_filter.update(
            rot.dot(centre_c) + pos, rot.dot(cov[3:, 3:]).dot(rot.T), observation.time_s
        )
        now = observation.time_s if observation.now_s is None else observation.now_s
        rotation_w = self.rotation_filter.estimate()
        centre_w, velocity_w = self.position_filter.predict(now)
        rotation = rot_now.T.dot(rotation_w)
        centre = rot_now.T.dot(centre_w - pos_now)
        s = d.features_of_pose(rotation, centre, k)
        depth = float(centre[2])
        if self.desired_interaction is None:
            lmat = d.interaction_matrix(s, depth, k)
        else:
            lmat = chosen_interaction(
                self.interaction,
                self.desired_interaction,
                lambda: d.interaction_matrix(s, depth, k),
            )
        estimate = FeatureState(s, state.s_star, s - state.s_star, lmat, depth, measured=False)
        # The target's motion as a camera twist (its filtered velocity; no rotation rate).
        twist = np.concatenate([-rot_now.T.dot(velocity_w), np.zeros(3)])
        return Estimate(estimate, lmat.dot(twist), camera_jacobian, lmat.dot(camera_jacobian))
