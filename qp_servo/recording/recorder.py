"""The per-step :class:`Recorder`: an observer of a closed-loop run logging to Rerun.

A :class:`Recorder` is an observer of :meth:`qp_servo.SimulatedLoop.run`:
it logs each :class:`~qp_servo.records.step_record.StepRecord` to an explicit
:class:`rerun.RecordingStream` (never the global one, so several recorders and streams
can live side by side) on two timelines, ``step`` (sequence) and ``sim_time``
(duration, s), and at the wall-clock ``log_time`` of the call: one row per step and
entity (the entities: :mod:`.paths`). It coordinates:

- :mod:`.static_scene` (with :mod:`.series`): what is logged once, when it starts;
- :mod:`.row_builder`: each step as a row of a batch (:mod:`.rows`), on the loop's
  thread, with :mod:`.trails` (the paths so far) and :mod:`.layout` (the layout and
  what it is framed on);
- :mod:`.images`: the camera images to encode, every ``image_every``-th step;
- :mod:`.worker`: the thread that encodes the images and, through :mod:`.sender`,
  sends each full batch as one chunk per entity (``send_columns``), in order.

A stream that only writes a file gets its rows in batches of :data:`FILE_BATCH_STEPS`
steps (fewer, larger chunks load faster) and, unless ``image_every`` is given, at most
:data:`~.images.FILE_IMAGE_RATE_HZ` images per simulated second; a stream that feeds a
viewer gets them in batches of :data:`BATCH_STEPS` steps or :data:`BATCH_SECONDS` and
every image. A given ``image_every`` is obeyed on either. A recorder takes other values
(and its JPEG encoder) as arguments. :meth:`Recorder.close` (or
:func:`~.sinks.close_stream`) sends the last rows; recorders still open at exit are
closed then.
"""

from __future__ import annotations

import atexit
import math
import time
import warnings

import cv2
import mujoco
import numpy as np
import rerun as rr

from ..palette import RGB
from ..records.step_record import RunInfo, StepRecord
from .images import FILE_IMAGE_RATE_HZ, JPEG_QUALITY, Encode, ImageEncoder, image_interval, to_bgr
from .joint_axes import JointAxes, JointBounds
from .layout import LayoutSender
from .paths import RunPaths
from .row_builder import STATUS_CODES, RowBuilder
from .rows import Rows
from .run import RecordedRun, run_layout
from .sender import RowSender
from .sinks import RecordingError
from .static_scene import log_plane_desired, log_static_scene
from .streams import OPEN_RECORDERS, stream_state
from .styles import LOG_FLOOR_PX
from .trails import RunTrails
from .worker import QUEUE_SIZE, Worker

__all__ = [
    "BATCH_SECONDS",
    "BATCH_STEPS",
    "FILE_BATCH_STEPS",
    # Defined with what they are about, importable from here as before:
    "FILE_IMAGE_RATE_HZ",
    "JPEG_QUALITY",
    "LOG_FLOOR_PX",
    "QUEUE_SIZE",
    "STATUS_CODES",
    "Recorder",
]

#: Steps of rows a :class:`Recorder` keeps before sending them (one chunk per entity),
#: on a stream that feeds a viewer...
BATCH_STEPS = 100
#: ... or wall time since the first kept row, in s (bounds a viewer's lag, as Rerun's
#: own batching does for logged rows).
BATCH_SECONDS = 0.2
#: Steps of rows per batch on a stream that only writes a file (no viewer waits).
FILE_BATCH_STEPS = 1000


def _close_open_recorders() -> None:
    for recorder in list(OPEN_RECORDERS):
        try:
            recorder.close()
        except RecordingError as exc:
            warnings.warn(f"closing a recorder at exit: {exc}", RuntimeWarning, stacklevel=1)


atexit.register(_close_open_recorders)


def _check_arguments(
    image_every: int | None,
    jpeg_quality: int,
    batch_steps: int | None,
    file_image_rate_hz: float | None,
) -> None:
    """Raises RecordingError for an argument of :class:`Recorder` out of its range."""
    if image_every is not None and (int(image_every) != image_every or image_every < 1):
        raise RecordingError(f"image_every must be an integer >= 1 or None (got {image_every!r})")
    if int(jpeg_quality) != jpeg_quality or not 1 <= jpeg_quality <= 100:
        raise RecordingError(f"jpeg_quality must be an integer in 1..100 (got {jpeg_quality!r})")
    if batch_steps is not None and (int(batch_steps) != batch_steps or batch_steps < 1):
        raise RecordingError(f"batch_steps must be an integer >= 1 (got {batch_steps!r})")
    if file_image_rate_hz is not None and not file_image_rate_hz > 0:
        raise RecordingError(
            f"file_image_rate_hz must be positive or None (got {file_image_rate_hz!r})"
        )


class Recorder:
    """Logs every control step of a run to a Rerun stream.

    Every step gets one row per entity, at its ``step`` and ``sim_time`` (and at the
    wall-clock ``log_time`` of the call, as :func:`rerun.log` would stamp it). To keep
    the loop fast, the rows are not logged one by one: they are kept column by column
    and sent every ``batch_steps`` steps (and at least every :data:`BATCH_SECONDS`
    of wall time unless the stream only writes a file) as one chunk per entity with
    ``send_columns``, and the JPEG encoding of the images runs on a worker thread
    (OpenCV releases the GIL), which also sends those chunks, in order. The queue to
    the worker is bounded: the loop waits rather than drop anything. :meth:`close`
    sends what is left, re-sends the layout framed on the whole run and stops the
    worker; :func:`close_stream` closes the stream's recorders that are still open.
    A viewer sees the steps in batches, as late as Rerun's own batching would show
    logged rows.

    Args:
        stream: An explicit recording stream (from :func:`open_stream`).
        info: The run's constants (:meth:`~qp_servo.SimulatedLoop.info`).
        model: The simulated model (geoms of the arm and the world).
        arm_bodies: Body ids whose poses are in ``StepRecord.body_positions``.
        prefix: Entity root ``/{prefix}`` (e.g. the preset) when runs share a stream.
        image_every: Log the camera image every this many steps (>= 1), as given;
            None: every step, or on a stream that only writes a file at most
            ``file_image_rate_hz`` images per simulated second.
        jpeg_quality: JPEG quality of the logged images, 1..100.
        send_blueprint: Send the layout of all recorders of ``stream`` (see
            :func:`blueprint`) when constructed, at the first step and on close.
        color: The controller's colour (RGB 0..255) on every series; by default the
            palette colour of ``prefix``'s position among the stream's prefixes
            (:func:`merge_recordings` recolours merged runs by their position).
        batch_steps: Steps of rows kept before they are sent (>= 1; default
            :data:`BATCH_STEPS`, or :data:`FILE_BATCH_STEPS` on a stream that only
            writes a file).
        batch_seconds: ... or wall time, s, since the first kept row (live streams).
        file_image_rate_hz: On a stream that only writes a file and without
            ``image_every``, at most this many images per simulated second; None: no
            cap.
        encode: The image encoder, ``cv2.imencode``'s signature (a test may pass one
            that fails or is slow).

    Attributes:
        stream: The stream recorded to.
        info: The run's constants.
        prefix: The run's prefix.
        color: Its colour on every series.
        batch_steps: Steps per batch.

    Raises:
        RecordingError: For invalid ``image_every``, ``jpeg_quality``, ``batch_steps``,
            ``file_image_rate_hz`` or body ids.
    """

    def __init__(
        self,
        stream: rr.RecordingStream,
        info: RunInfo,
        model: mujoco.MjModel,
        arm_bodies: np.ndarray,
        prefix: str = "",
        image_every: int | None = None,
        jpeg_quality: int = JPEG_QUALITY,
        *,
        send_blueprint: bool = True,
        color: RGB | None = None,
        batch_steps: int | None = None,
        batch_seconds: float = BATCH_SECONDS,
        file_image_rate_hz: float | None = FILE_IMAGE_RATE_HZ,
        encode: Encode = cv2.imencode,
    ) -> None:
        _check_arguments(image_every, jpeg_quality, batch_steps, file_image_rate_hz)
        bodies = np.asarray(arm_bodies, dtype=int).reshape(-1)
        if bodies.size and (bodies.min() < 1 or bodies.max() >= model.nbody):
            raise RecordingError(f"arm body ids must be in 1..{model.nbody - 1} (got {bodies})")
        state = stream_state(stream)
        self.stream = stream
        self.info = info
        self.prefix = prefix
        if batch_steps is None:
            batch_steps = BATCH_STEPS if state.live else FILE_BATCH_STEPS
        self.batch_steps = int(batch_steps)
        self._batch_seconds = float(batch_seconds) if state.live else math.inf
        # Every image_every-th image; without it, on a file at most file_image_rate_hz.
        every = image_interval(
            image_every, info.rate_hz, None if state.live else file_image_rate_hz
        )
        self._images = ImageEncoder(every, jpeg_quality, encode)
        axes = JointAxes.of(info.robot, tuple(info.joint_names), model)
        layout = run_layout(info, axes)
        self.color = state.add_run(prefix, tuple(info.joint_names), layout, color)
        self._run = RecordedRun(
            info,
            RunPaths.of(prefix, [model.body(int(b)).name or f"body{b}" for b in bodies]),
            axes,
            JointBounds.of(info.q_min, info.q_max, info.qdot_max),
            layout,
            self.color,
        )
        self._builder = RowBuilder(self._run)
        self._sender = RowSender(stream, self._run, self._images)
        self._trails = RunTrails()
        self._rows = self._new_rows()
        self._closed = True  # Until the worker runs.
        log_static_scene(stream, self._run, model, bodies, state.colors)
        self._layout = LayoutSender(stream, send_blueprint)
        # A recorder dropped without close() is still collected (and closed by __del__).
        self._worker = Worker(f"qp_servo recorder {prefix or 'run'}")
        self._closed = False
        OPEN_RECORDERS.add(self)

    @property
    def image_every(self) -> int:
        """Steps between two logged images (the one given, else every step, or fewer
        on a stream to a file)."""
        return self._images.every

    @property
    def jpeg_quality(self) -> int:
        return self._images.quality

    def _new_rows(self) -> Rows:
        return Rows(self.batch_steps, len(self._run.paths.bodies), len(self.info.joint_names))

    def __call__(self, record: StepRecord) -> None:
        """Keep ``record`` as the next row (and its image, for the worker to encode);
        queue the batch when it is full or old enough.

        Raises:
            RecordingError: The recorder is closed, or its worker failed.
        """
        if self._closed:
            raise RecordingError("the recorder is closed")
        self._worker.check()
        rows = self._rows
        now = time.perf_counter()
        if rows.n == 0:
            rows.started = now
        self._layout.add(record)
        if self._builder.add(rows, record):
            log_plane_desired(self.stream, self._run, rows.points.desired[-1])
        i = rows.n - 1
        self._trails.add(record, rows.points.detected[i] if record.error is not None else None)
        step = int(rows.step[i])
        if record.image is not None and self._images.due(step):
            times = int(rows.sim_ns[i]), int(rows.log_ns[i])
            self._worker.submit(self._images.encode, step, *times, to_bgr(record.image))
        if rows.n == self.batch_steps or now - rows.started >= self._batch_seconds:
            self._worker.submit(self._sender.send, rows, self._trails.due(rows, final=False))
            self._rows = self._new_rows()

    def close(self) -> None:
        """Send the buffered rows and images, re-send the layout framed on the whole
        run, and stop the worker thread; idempotent.

        :func:`close_stream` closes the stream's recorders that are still open, and
        recorders left open are closed at exit or when garbage-collected.

        Raises:
            RecordingError: The worker failed to encode or send something (raised once).
        """
        if getattr(self, "_closed", True):  # Also after an __init__ that raised.
            return
        self._closed = True
        OPEN_RECORDERS.discard(self)
        self._layout.close()
        # The last rows and images; on the worker's thread (a finalizer run there) they
        # are sent in place.
        rows = self._rows
        self._worker.finish(self._sender.send, rows, self._trails.due(rows, final=True))

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # A finalizer has nobody to raise to.
            pass
