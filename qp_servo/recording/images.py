"""The camera images of a recording (``R/world/camera/image``, :mod:`.paths`): which
steps get one, their JPEG encoding on the recorder's worker thread, and the chunk they
are sent in.

What a recording weighs is its images (a 20 s run at 50 Hz: 1000 JPEGs of ~8 kB, 85 %
of a comparison's file at quality 80). Unless told how many steps apart to log them, a
stream that only writes a file therefore keeps at most :data:`FILE_IMAGE_RATE_HZ`
images per simulated second (enough to scrub; the 3-D pose and every plot keep every
step) at :data:`JPEG_QUALITY`; an interval given is obeyed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import cv2
import numpy as np
import rerun as rr

#: At most this many images per simulated second on a stream that only writes a file,
#: when no interval is given.
FILE_IMAGE_RATE_HZ = 10.0
#: JPEG quality of the logged images (the scene is flat colours: 60 keeps the sphere's
#: and the marker's edges clean at 70 % of the bytes of 80).
JPEG_QUALITY = 60

#: An image encoder with ``cv2.imencode``'s signature: (extension, image, parameters)
#: -> (ok, encoded bytes).
Encode = Callable[[str, np.ndarray, list[int]], tuple[bool, np.ndarray]]


class EncodedImage(NamedTuple):
    """One encoded image and the times of its step (ns)."""

    step: int
    sim_ns: int
    log_ns: int
    jpeg: bytes


def image_interval(every: int | None, rate_hz: float, file_rate_hz: float | None) -> int:
    """Steps between two logged images: ``every`` when given (obeyed as it is); else
    every step, or on a stream that only writes a file (``file_rate_hz`` given) at most
    ``file_rate_hz`` images per simulated second at a control rate of ``rate_hz`` (Hz)."""
    if every is not None:
        return int(every)
    if file_rate_hz is None:
        return 1
    return max(1, math.ceil(float(rate_hz) / file_rate_hz - 1e-9))


def to_bgr(image: np.ndarray) -> np.ndarray:
    """An RGB image as the BGR copy the encoder takes (the copy is the worker's own:
    the loop may reuse the image)."""
    return cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2BGR)


class ImageEncoder:
    """Encodes the images of every ``every``-th step as JPEG and keeps them until sent.

    :meth:`encode` and :meth:`send` run on the recorder's worker thread, in order.

    Args:
        every: Steps between two images (>= 1).
        quality: JPEG quality, 1..100.
        encode: The encoder (a test may pass one that fails or is slow).
    """

    def __init__(self, every: int, quality: int, encode: Encode = cv2.imencode) -> None:
        self.every = int(every)
        self.quality = int(quality)
        self._encode = encode
        self._parameters = [int(cv2.IMWRITE_JPEG_QUALITY), self.quality]
        self._encoded: list[EncodedImage] = []  # Not sent yet.

    def due(self, step: int) -> bool:
        """Whether step ``step`` gets an image."""
        return step % self.every == 0

    def encode(self, step: int, sim_ns: int, log_ns: int, bgr: np.ndarray) -> None:
        """Encode one image (of :func:`to_bgr`); it is sent with the rows of its batch."""
        ok, jpeg = self._encode(".jpg", bgr, self._parameters)
        if ok:
            self._encoded.append(EncodedImage(step, sim_ns, log_ns, jpeg.tobytes()))

    def send(self, stream: rr.RecordingStream, entity: str) -> None:
        """Send the images encoded so far to ``entity`` as one chunk (EncodedImage, on
        the ``step``, ``sim_time`` and ``log_time`` timelines)."""
        images, self._encoded = self._encoded, []
        if not images:
            return
        stream.send_columns(
            entity,
            indexes=[
                rr.TimeColumn("step", sequence=[im.step for im in images]),
                rr.TimeColumn(
                    "sim_time",
                    duration=np.array([im.sim_ns for im in images], dtype="timedelta64[ns]"),
                ),
                rr.TimeColumn(
                    "log_time",
                    timestamp=np.array([im.log_ns for im in images], dtype="datetime64[ns]"),
                ),
            ],
            columns=rr.EncodedImage.columns(
                blob=[im.jpeg for im in images], media_type=["image/jpeg"] * len(images)
            ),
        )
