"""What a step record measures besides the law's command: the descriptor's view of the
clean detection (MAE, overlay points, feature error) and the ground-truth errors.

Shared by the simulated loop and the wall-clock loop, so that their records and
metrics mean the same (definitions: :mod:`qp_servo.metrics`).
"""

from __future__ import annotations

import numpy as np

from ..camera import CameraIntrinsics
from ..exceptions import GeometryError
from ..laws.base import Command, Law
from ..targets.base import Detection, Target


def descriptor_view(
    law: Law,
    intrinsics: CameraIntrinsics,
    clean: Detection | None,
    command: Command,
    reuse_features: bool,
) -> tuple[float, np.ndarray | None, np.ndarray | None]:
    """MAE (px), overlay points (k, 2) px and feature error e = s - s* of the law's
    descriptor, measured on the clean detection (without added noise).

    Args:
        law: The law (its descriptor and s*).
        intrinsics: The camera.
        clean: This step's clean detection, or None.
        command: The law's command; its features are reused when ``reuse_features``
            and they were measured (not estimated).
        reuse_features: Whether the law was given ``clean`` itself this step.

    Returns:
        ``(nan, None, None)`` when there is no usable detection.
    """
    descriptor = law.descriptor
    if clean is None or not descriptor.usable(clean):
        return float("nan"), None, None
    try:
        mae = float(np.mean(np.abs(descriptor.pixel_error(clean, intrinsics))))
        state = command.features
        if state is not None and state.measured and reuse_features:
            s = state.s
        else:
            s = descriptor.features(clean, intrinsics)
        points = descriptor.image_points(s, intrinsics)
    except GeometryError:
        return float("nan"), None, None
    return mae, points, s - law.s_star


def truth_errors(
    target: Target,
    intrinsics: CameraIntrinsics,
    desired_depth: float,
    rotation: np.ndarray,
    p_cam: np.ndarray,
) -> tuple[float, float]:
    """Ground truth: the target's image error (px: the sphere's centre, or the mean of
    the marker's corners, against the desired image) and depth error
    :math:`|Z - Z^*|` (m).

    Args:
        rotation: Camera-from-target rotation (3, 3).
        p_cam: The target's centre in the optical frame (3,), m.
    """
    image = target.image_error(rotation, p_cam, intrinsics, desired_depth)
    return image, abs(float(p_cam[2]) - desired_depth)
