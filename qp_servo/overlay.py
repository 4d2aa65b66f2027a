"""The detection drawn on the eye image (``qp-servo demo --save``).

:func:`draw_detection` draws, on a copy of an RGB image, the detected silhouette
ellipse, its centre, the blob's centroid (they differ for a truncated blob), the
feature points measured on it and the desired points, in the colours of the
recordings (green: measured, yellow: desired), with a one-line caption in pixels.
"""

from __future__ import annotations

import cv2
import numpy as np

from .palette import DESIRED_COLOR, DETECTED_COLOR
from .vision import SphereDetection

#: RGB colours (the detected and desired ones are the recordings', from the palette).
CENTROID_COLOR = (255, 255, 255)
CAPTION_COLOR = (255, 255, 255)

_OUTLINE_POINTS = 180


def _pixel(point) -> tuple[int, int]:
    return int(round(float(point[0]))), int(round(float(point[1])))


def draw_detection(
    image: np.ndarray,
    detection: SphereDetection | None,
    desired_points: np.ndarray | None = None,
    points: np.ndarray | None = None,
    caption: bool = True,
) -> np.ndarray:
    """A copy of ``image`` (H x W x 3 RGB, uint8) with the detection drawn on it.

    Args:
        image: The eye image.
        detection: What :func:`qp_servo.vision.detect_sphere` found (its ellipse), a
            :class:`~qp_servo.marker.MarkerDetection` (its quad; corner 0, top-left,
            boxed), or None (only the desired points and a "no target" caption).
        desired_points: Desired image points (n, 2) in px, drawn as yellow rings.
        points: Measured feature points (n, 2) in px (e.g. a descriptor's
            ``image_points``), drawn as green dots.
        caption: Write the centre and radius (px) in the top-left corner.

    Returns:
        The drawn image (same shape and dtype; the input is not modified).
    """
    out = np.ascontiguousarray(np.array(image, dtype=np.uint8, copy=True))
    if out.ndim != 3 or out.shape[2] != 3:
        raise ValueError(f"expected an H x W x 3 RGB image, got shape {image.shape}")
    scale = max(1, round(min(out.shape[:2]) / 240))  # Line widths for the image size.
    if desired_points is not None:
        for p in np.asarray(desired_points, dtype=float).reshape(-1, 2):
            cv2.circle(out, _pixel(p), 5 * scale, DESIRED_COLOR, 2 * scale, cv2.LINE_AA)
    text = "no target"
    if detection is not None and hasattr(detection, "corners"):  # A marker.
        corners = np.asarray(detection.corners, dtype=float)
        cv2.polylines(
            out, [np.round(corners).astype(np.int32)], True, DETECTED_COLOR, scale, cv2.LINE_AA
        )
        cv2.drawMarker(out, _pixel(corners[0]), CENTROID_COLOR, cv2.MARKER_SQUARE, 8 * scale, scale)
        text = (
            f"marker {detection.marker_id}, corner 0 ({corners[0, 0]:.1f}, {corners[0, 1]:.1f}) px"
        )
        text += ", partial" if detection.partial else ""
    elif detection is not None:
        ellipse = detection.ellipse
        outline = ellipse.point_at(np.linspace(0.0, 2.0 * np.pi, _OUTLINE_POINTS, endpoint=False))
        cv2.polylines(
            out, [np.round(outline).astype(np.int32)], True, DETECTED_COLOR, scale, cv2.LINE_AA
        )
        cv2.drawMarker(
            out, _pixel(ellipse.center), DETECTED_COLOR, cv2.MARKER_CROSS, 8 * scale, scale
        )
        cv2.drawMarker(
            out,
            _pixel(detection.center),
            CENTROID_COLOR,
            cv2.MARKER_TILTED_CROSS,
            5 * scale,
            scale,
        )
        text = (
            f"centre ({ellipse.center[0]:.1f}, {ellipse.center[1]:.1f}) px, "
            f"r = {detection.radius:.1f} px" + (", truncated" if detection.truncated else "")
        )
    if points is not None:
        for p in np.asarray(points, dtype=float).reshape(-1, 2):
            cv2.circle(out, _pixel(p), 3 * scale, DETECTED_COLOR, -1, cv2.LINE_AA)
    if caption:
        cv2.putText(
            out,
            text,
            (4 * scale, 12 * scale),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.4 * scale,
            CAPTION_COLOR,
            max(1, scale // 2),
            cv2.LINE_AA,
        )
    return out
