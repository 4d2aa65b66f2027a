"""What the camera does wrong: pixel noise, dropped frames and latency, as one model
the closed loop is given (:class:`CameraFaults`).

Per control step the loop hands the fault model the clean detection with the joint
state and time of its image; the model returns the frame the law receives this step:
``(detection, q_at_image, t_image)``, or None when no frame arrives (dropped, or the
first ``latency_steps`` steps of a delayed camera). Its randomness comes from the
generator it is reset with, so a run is deterministic for its seed.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from ..exceptions import InvalidScenario

Frame = tuple[object | None, np.ndarray, float]


@dataclass
class CameraFaults:
    """Noise, drops and latency of the camera.

    Attributes:
        pixel_noise_px: Std of the Gaussian noise, px, added by the detection's own
            ``with_pixel_noise(sigma_px, rng)``: on a sphere's ellipse centre and
            semi-axes (:func:`~qp_servo.targets.sphere.detection.with_pixel_noise`), on
            each coordinate of a marker's corners
            (:func:`~qp_servo.targets.marker.detection.with_corner_noise`).
        drop_frames: Probability in [0, 1) that a frame is lost.
        latency_steps: Frames reach the law this many control steps late.
    """

    pixel_noise_px: float = 0.0
    drop_frames: float = 0.0
    latency_steps: int = 0
    _pending: deque = field(default_factory=deque, init=False, repr=False)
    _noise_rng: np.random.Generator | None = field(default=None, init=False, repr=False)
    _drop_rng: np.random.Generator | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        if not self.pixel_noise_px >= 0.0:
            raise InvalidScenario(f"pixel noise must be >= 0, got {self.pixel_noise_px}")
        if not 0.0 <= self.drop_frames < 1.0:
            raise InvalidScenario(f"drop_frames must be in [0, 1), got {self.drop_frames}")
        if self.latency_steps < 0:
            raise InvalidScenario(f"latency_steps must be >= 0, got {self.latency_steps}")

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode with this generator (noise and drops draw from children)."""
        self._noise_rng, self._drop_rng = rng.spawn(2)
        self._pending.clear()

    def deliver(self, detection, q: np.ndarray, time_s: float) -> Frame | None:
        """The frame the law gets this step, given this step's clean detection."""
        assert self._drop_rng is not None, "reset() first"
        dropped = self.drop_frames > 0.0 and self._drop_rng.random() < self.drop_frames
        seen = detection
        if seen is not None and self.pixel_noise_px > 0.0:  # Each detection's own model.
            seen = seen.with_pixel_noise(self.pixel_noise_px, self._noise_rng)
        self._pending.append(None if dropped else (seen, q, time_s))
        return self._pending.popleft() if len(self._pending) > self.latency_steps else None
