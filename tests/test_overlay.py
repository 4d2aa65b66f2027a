"""Tests of the detection overlay (qp_servo.overlay)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from qp_servo.outputs.overlay import DESIRED_COLOR, DETECTED_COLOR, draw_detection
from qp_servo.targets.sphere.detection import detect_sphere

W, H = 320, 240
CENTER, RADIUS = (200, 100), 30


@pytest.fixture(scope="module")
def image() -> np.ndarray:
    """A red disc on a dark background, as the eye camera sees the sphere."""
    img = np.full((H, W, 3), 20, dtype=np.uint8)
    cv2.circle(img, CENTER, RADIUS, (220, 10, 10), -1)
    return img


def _mask(img: np.ndarray, color) -> np.ndarray:
    return np.all(np.abs(img.astype(int) - np.array(color)) <= 30, axis=2)


def test_draws_the_ellipse_and_centre(image) -> None:
    det = detect_sphere(image)
    assert det is not None
    out = draw_detection(image, det)
    assert out.shape == image.shape and out.dtype == np.uint8
    assert not np.shares_memory(out, image) and image[CENTER[1], CENTER[0], 1] == 10
    green = _mask(out, DETECTED_COLOR)
    ys, xs = np.nonzero(green)
    # The outline lies on the disc's rim; the centre marker on its centre.
    rim = np.hypot(xs - CENTER[0], ys - CENTER[1])
    on_rim = np.abs(rim - RADIUS) <= 3
    near_centre = rim <= 6
    assert on_rim.sum() > 100 and near_centre.sum() > 5
    assert np.all(on_rim | near_centre)
    # Outline all the way round: green pixels in every 30-degree sector.
    angles = np.degrees(np.arctan2(ys - CENTER[1], xs - CENTER[0]))[on_rim]
    assert len(np.unique(((angles + 180) // 30).astype(int))) == 12


def test_desired_points_and_no_detection(image) -> None:
    desired = np.array([[160.0, 120.0], [40.0, 40.0]])
    out = draw_detection(image, None, desired_points=desired)
    yellow = _mask(out, DESIRED_COLOR)
    for u, v in desired.astype(int):
        ring = yellow[v - 7 : v + 8, u - 7 : u + 8]
        assert ring.sum() > 10  # A ring drawn around each desired point.
    assert not _mask(out, DETECTED_COLOR).any()  # Nothing detected, nothing green.


def test_rejects_non_rgb() -> None:
    with pytest.raises(ValueError, match="RGB"):
        draw_detection(np.zeros((10, 10), dtype=np.uint8), None)


def test_a_key_says_what_the_rings_and_dots_are(image) -> None:
    """The demo's image explains itself: a green dot and a yellow ring, each with its
    words, in the bottom-left corner (only for what is drawn)."""
    det = detect_sphere(image)
    corner = (slice(H - 40, H), slice(0, 120))
    both = draw_detection(image, det, desired_points=[[160.0, 120.0]], points=[[200.0, 100.0]])
    assert _mask(both[corner], DETECTED_COLOR).any() and _mask(both[corner], DESIRED_COLOR).any()
    assert _mask(both[corner], (255, 255, 255)).sum() > 50  # The words.
    bare = draw_detection(image, det)
    assert not _mask(bare[corner], (255, 255, 255)).any()  # No key without points.
