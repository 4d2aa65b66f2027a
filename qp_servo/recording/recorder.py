"""The per-step :class:`Recorder`: an observer of a closed-loop run logging to Rerun.

A :class:`Recorder` is an observer of :meth:`qp_servo.loop.closed_loop.ClosedLoop.run`: it logs each
:class:`~qp_servo.loop.step_record.StepRecord` to an explicit :class:`rerun.RecordingStream`
(never the global one, so several recorders and streams can live side by side) on two
timelines, ``step`` (sequence) and ``sim_time`` (duration, s): one row per step and
entity, sent in batches of steps (``send_columns``) with the JPEG encoding on a worker
thread; :meth:`Recorder.close` (or :func:`~.sinks.close_stream`) sends the last ones.
Its entities are listed in :mod:`.paths`.

The batch sizes default to :data:`BATCH_STEPS` and :data:`BATCH_SECONDS`; a recorder
takes others (and its JPEG encoder) as arguments.
"""

from __future__ import annotations

import atexit
import math
import queue
import threading
import time
import warnings
from collections.abc import Callable

import cv2
import mujoco
import numpy as np
import rerun as rr

from ..laws.status import LawStatus
from ..loop.step_record import RunInfo, StepRecord
from ..outputs.palette import DESIRED_COLOR, DETECTED_COLOR, NEUTRAL, color_at
from .blueprints import blueprint
from .geoms import geom_archetype, geom_name, xyzw
from .paths import entity_root
from .rows import ERROR_KEYS, Rows, points_column
from .sinks import RecordingError
from .streams import OPEN_RECORDERS, stream_state
from .styles import series_colors

#: Steps of rows a :class:`Recorder` keeps before sending them (one chunk per entity).
BATCH_STEPS = 100
#: ... or wall time since the first kept row, in s, unless the stream only writes a file
#: (bounds a viewer's lag, as Rerun's own batching does for logged rows).
BATCH_SECONDS = 0.2
#: Jobs (images to encode, batches to send) waiting for a recorder's worker thread;
#: the loop waits when the queue is full.
QUEUE_SIZE = 4

#: Status words and their code in ``law/status_code``: :attr:`LawStatus.code` (``held``
#: has its own; a word that is no :class:`LawStatus` is -1).
STATUS_CODES: dict[str, int] = {status.value: status.code for status in LawStatus}
#: Steps of the rolling median and p90 of the law's step time (``law/step_time_rolling``).
STEP_TIME_WINDOW = 25
#: ... from this many steps on (the run's first steps include one-off set-up costs).
STEP_TIME_MIN_SAMPLES = 5
#: Floor of the log10 error series, px or cm (a zero error is drawn at log10 of this).
LOG_FLOOR_PX = 1e-3


_ERROR_LABELS = ("MAE (px)", "centre error (px)", "depth error (cm)")
#: Depth errors are recorded in cm, as in the tables and the figure.
_ERROR_SCALES = {"depth_error_m": 100.0}
#: Entity of each error below ``errors/`` (the depth is in cm).
_ERROR_ENTITIES = {
    "mae_px": "mae_px",
    "center_error_px": "center_error_px",
    "depth_error_m": "depth_error_cm",
}
_LOG_LABELS = {
    "mae_px": "log10 MAE (log10 px)",
    "center_error_px": "log10 centre error (log10 px)",
    "depth_error_m": "log10 depth error (log10 cm)",
}
_STATUS_LEVELS = {
    "ok": rr.TextLogLevel.INFO,
    "held": rr.TextLogLevel.DEBUG,
    "fallback": rr.TextLogLevel.ERROR,
}

_LIMIT_COLOR = NEUTRAL
#: Image points are drawn this many UI points across whatever the zoom (negative radii
#: are UI points in Rerun).
_DETECTED_RADIUS = rr.components.Radius.ui_points(4.0)
_DESIRED_RADIUS = rr.components.Radius.ui_points(6.0)
_TARGET_COLOR = (217, 13, 13)


def _close_open_recorders() -> None:
    for recorder in list(OPEN_RECORDERS):
        try:
            recorder.close()
        except RecordingError as exc:
            warnings.warn(f"closing a recorder at exit: {exc}", RuntimeWarning, stacklevel=1)


atexit.register(_close_open_recorders)


def _run_job(failed: list[BaseException], job) -> None:
    if failed:
        return  # Already failed: skip (the loop's thread raises).
    func, args = job
    try:
        func(*args)
    except BaseException as exc:  # Reported to the loop's thread.
        failed.append(exc)


def _run_jobs(jobs: queue.Queue, failed: list[BaseException]) -> None:
    """A recorder's worker thread: runs its queued jobs in order until ``None``."""
    while True:
        job = jobs.get()
        if job is None:
            return
        _run_job(failed, job)
        del job  # Drops the recorder's bound method before waiting again.


class Recorder:
    """Logs every control step of a run to a Rerun stream.

    Every step gets one row per entity, at its ``step`` and ``sim_time`` (and at the
    wall-clock ``log_time`` of the call, as :func:`rerun.log` would stamp it). To keep
    the loop fast, the rows are not logged one by one: they are kept column by column
    and sent every :data:`BATCH_STEPS` steps (and at least every :data:`BATCH_SECONDS`
    of wall time unless the stream only writes a file) as one chunk per entity with
    ``send_columns``, and the JPEG encoding of the images runs on a worker thread
    (OpenCV releases the GIL), which also sends those chunks, in order. The queue to
    the worker is bounded: the loop waits rather than drop anything. :meth:`close`
    sends what is left and stops the worker; :func:`close_stream` closes the stream's
    recorders that are still open. A viewer sees the steps in batches, as late as
    Rerun's own batching would show logged rows.

    Args:
        stream: An explicit recording stream (from :func:`open_stream`).
        info: The run's constants (:meth:`ClosedLoop.info`).
        model: The simulated model (geoms of the arm and the world).
        arm_bodies: Body ids whose poses are in ``StepRecord.body_positions``.
        prefix: Entity root ``/{prefix}`` (e.g. the preset) when runs share a stream.
        image_every: Log the camera image every this many steps (>= 1).
        jpeg_quality: JPEG quality of the logged images, 1..100.
        send_blueprint: Send the layout of all recorders of ``stream`` (see
            :func:`blueprint`) when constructed.
        batch_steps: Steps of rows kept before they are sent (>= 1).
        batch_seconds: ... or wall time, s, since the first kept row (live streams).
        encode: The image encoder, ``cv2.imencode``'s signature (a test may pass one
            that fails or is slow).
        color: The controller's colour (RGB 0..255) on every series; by default the
            palette colour of ``prefix``'s position among the stream's prefixes
            (:func:`merge_recordings` recolours merged runs by their position).

    Raises:
        RecordingError: For invalid ``image_every``, ``jpeg_quality`` or body ids.
    """

    def __init__(
        self,
        stream: rr.RecordingStream,
        info: RunInfo,
        model: mujoco.MjModel,
        arm_bodies: np.ndarray,
        prefix: str = "",
        image_every: int = 1,
        jpeg_quality: int = 80,
        *,
        send_blueprint: bool = True,
        color: tuple[int, int, int] | None = None,
        batch_steps: int = BATCH_STEPS,
        batch_seconds: float = BATCH_SECONDS,
        encode: Callable[[str, np.ndarray, list[int]], tuple[bool, np.ndarray]] = cv2.imencode,
    ) -> None:
        if int(image_every) != image_every or image_every < 1:
            raise RecordingError(f"image_every must be an integer >= 1 (got {image_every!r})")
        if int(jpeg_quality) != jpeg_quality or not 1 <= jpeg_quality <= 100:
            raise RecordingError(
                f"jpeg_quality must be an integer in 1..100 (got {jpeg_quality!r})"
            )
        if int(batch_steps) != batch_steps or batch_steps < 1:
            raise RecordingError(f"batch_steps must be an integer >= 1 (got {batch_steps!r})")
        bodies = np.asarray(arm_bodies, dtype=int).reshape(-1)
        if bodies.size and (bodies.min() < 1 or bodies.max() >= model.nbody):
            raise RecordingError(f"arm body ids must be in 1..{model.nbody - 1} (got {bodies})")
        self.stream = stream
        self.info = info
        self.prefix = prefix
        self.image_every = int(image_every)
        self.jpeg_quality = int(jpeg_quality)
        self.batch_steps = int(batch_steps)
        self._imencode = encode
        self.root = entity_root(prefix)
        r = self.root
        self.world = f"{r}/world"
        self.camera = f"{r}/world/camera"
        self.image = f"{r}/world/camera/image"
        self.target = f"{r}/world/target"
        self.body_paths = [
            f"{r}/world/arm/{rr.escape_entity_path_part(model.body(int(b)).name or f'body{b}')}"
            for b in bodies
        ]
        self.joint_paths = [f"{r}/joints/{rr.escape_entity_path_part(j)}" for j in info.joint_names]
        self._encode = [int(cv2.IMWRITE_JPEG_QUALITY), self.jpeg_quality]
        self._last_status: str | None = None
        self._q_bounds = np.stack([info.q_min, info.q_max], axis=1).astype(float)
        self._qdot_max = np.asarray(info.qdot_max, dtype=float)
        self._rows = self._new_rows()
        self._law_tail = np.zeros(0)  # Last step times before this batch (worker thread).
        self._law_seen = 0  # Step times sent so far.
        self._closed = True  # Until the worker runs.
        self._failed: list[BaseException] = []  # The worker's error, if any.
        self._reported = False
        self._jobs: queue.Queue = queue.Queue(maxsize=QUEUE_SIZE)
        self._images: list[tuple[int, int, int, bytes]] = []  # Encoded, not yet sent.
        state = stream_state(stream)
        if prefix not in state.prefixes:
            state.prefixes.append(prefix)
        state.joint_names = tuple(info.joint_names)
        self.color = tuple(color) if color is not None else color_at(state.prefixes.index(prefix))
        self._log_static(model, bodies)
        self._batch_seconds = float(batch_seconds) if state.live else math.inf
        # The layout is framed on the camera and target of the stream's first step: sent
        # now if that is known, else at the first step (or on close, for no step).
        self._send_blueprint = send_blueprint
        self._framed = state.frame is not None
        if send_blueprint and self._framed:
            stream.send_blueprint(
                blueprint(state.prefixes, frame=state.frame, joint_names=state.joint_names)
            )
        # The thread holds the queue, not the recorder: a recorder dropped without close()
        # is still collected (and closed by __del__).
        self._worker = threading.Thread(
            target=_run_jobs,
            args=(self._jobs, self._failed),
            name=f"qp_servo recorder {prefix or 'run'}",
            daemon=True,
        )
        self._worker.start()
        self._closed = False
        OPEN_RECORDERS.add(self)

    def _new_rows(self) -> Rows:
        return Rows(self.batch_steps, len(self.body_paths), len(self.joint_paths))

    # ------------------------------------------------------------------ static

    def _log_static(self, model: mujoco.MjModel, bodies: np.ndarray) -> None:
        log, info, r = self.stream.log, self.info, self.root
        k = info.intrinsics
        name = info.controller
        log(
            f"{r}/info",
            rr.TextDocument(
                f"# {name}\n\n"
                f"- law: `{info.law}`\n- descriptor: `{info.descriptor}` "
                f"({', '.join(info.feature_names)})\n"
                f"- control rate: {info.rate_hz:g} Hz\n"
                f"- camera: {k.width}x{k.height} px, f = {k.f:.1f} px, "
                f"c = ({k.cx:g}, {k.cy:g}) px\n",
                media_type=rr.MediaType.MARKDOWN,
            ),
            static=True,
        )
        log(self.world, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        # World-fixed geoms (the pedestal); planes are left to the viewer's grid.
        index = 0
        for gid in np.flatnonzero(model.geom_bodyid == 0):
            arch = geom_archetype(model, int(gid))
            if arch is not None:
                log(f"{self.world}/scene/{geom_name(model, int(gid), index)}", arch, static=True)
            index += 1
        for body, path in zip(bodies, self.body_paths, strict=True):
            for i, gid in enumerate(np.flatnonzero(model.geom_bodyid == body)):
                arch = geom_archetype(model, int(gid))
                if arch is not None:
                    log(f"{path}/{geom_name(model, int(gid), i)}", arch, static=True)
        log(
            self.image,
            rr.Pinhole(
                image_from_camera=np.array([[k.f, 0.0, k.cx], [0.0, k.f, k.cy], [0.0, 0.0, 1.0]]),
                resolution=[k.width, k.height],
                camera_xyz=rr.ViewCoordinates.RDF,
                image_plane_distance=0.15,
            ),
            static=True,
        )
        log(
            f"{self.image}/detected",
            rr.Points2D.from_fields(
                colors=[DETECTED_COLOR], radii=[_DETECTED_RADIUS], draw_order=[20.0]
            ),
            static=True,
        )
        log(
            f"{self.image}/desired",
            rr.Points2D.from_fields(
                colors=[DESIRED_COLOR], radii=[_DESIRED_RADIUS], draw_order=[10.0]
            ),
            static=True,
        )
        log(
            self.target,
            info.target.rerun_shape(info.target_rotation),
            static=True,
        )
        estimate = info.target.rerun_estimate()
        if estimate is not None:
            log(f"{self.target}_estimate", estimate, static=True)
        for sub, names, widths in self._series(info):
            log(
                f"{r}/{sub}",
                rr.SeriesLines(
                    names=names, colors=series_colors(sub, len(names), self.color), widths=widths
                ),
                static=True,
            )
        log(
            f"{r}/law/status_code",
            rr.SeriesPoints(
                names=f"{name}: status code",
                colors=series_colors("law/status_code", 1, self.color),
                marker_sizes=[3.0],
            ),
            static=True,
        )

    @staticmethod
    def _series(info: RunInfo) -> list[tuple[str, list[str], list[float]]]:
        """(entity below the root, series names, line widths) of every line series."""
        name = info.controller
        series = [
            (
                "errors/features",
                [
                    f"{name}: e[{f}] ({unit})"
                    for f, unit in zip(info.feature_names, info.feature_units, strict=True)
                ],
                [1.5] * len(info.feature_names),
            )
        ]
        for key, label in zip(ERROR_KEYS, _ERROR_LABELS, strict=True):
            series.append((f"errors/{_ERROR_ENTITIES[key]}", [f"{name}: {label}"], [2.0]))
        for key, label in _LOG_LABELS.items():
            series.append((f"errors/log10/{_ERROR_ENTITIES[key]}", [f"{name}: {label}"], [2.0]))
        for j in info.joint_names:
            series.append(
                (
                    f"joints/{rr.escape_entity_path_part(j)}/position",
                    [f"{name}: q {j} (rad)", f"q_min {j} (rad)", f"q_max {j} (rad)"],
                    [2.0, 1.0, 1.0],
                )
            )
            series.append(
                (
                    f"joints/{rr.escape_entity_path_part(j)}/velocity",
                    [
                        f"{name}: qdot_cmd {j} (rad/s)",
                        f"{name}: qdot measured {j} (rad/s)",
                        f"-qdot_max {j} (rad/s)",
                        f"qdot_max {j} (rad/s)",
                    ],
                    [2.0, 1.0, 1.0, 1.0],
                )
            )
        series.append(("law/step_time_us", [f"{name}: law step time (us)"], [1.0]))
        series.append(
            ("law/step_time_rolling/median_us", [f"{name}: law step time, median (us)"], [2.0])
        )
        series.append(("law/step_time_rolling/p90_us", [f"{name}: law step time, p90 (us)"], [1.0]))
        return series

    # ------------------------------------------------------------------ per step

    def __call__(self, record: StepRecord) -> None:
        if self._closed:
            raise RecordingError("the recorder is closed")
        if self._failed:
            self._raise_failure()
        rows = self._rows
        i = rows.n
        now = time.perf_counter()
        if i == 0:
            rows.started = now
        step = int(record.step)
        if not self._framed:
            self._frame(record)
        # The times rr.log would give the row (set_time rounds seconds to ns).
        sim_ns = round(1e9 * float(record.time_s))
        log_ns = time.time_ns()
        rows.step[i] = step
        rows.sim_ns[i] = sim_ns
        rows.log_ns[i] = log_ns
        # Copies (row assignments): the record's arrays may be reused by the loop.
        rows.camera_t[i] = record.camera_position
        rows.camera_r[i] = record.camera_rotation
        rows.body_t[i] = record.body_positions
        rows.body_q[i] = record.body_quaternions
        rows.target[i] = record.target_position
        rows.q[i] = record.q
        rows.qdot[i] = record.qdot
        rows.qdot_cmd[i] = record.qdot_cmd
        rows.law_us[i] = float(record.law_time_us)
        status = record.solver_status
        rows.status_code[i] = float(STATUS_CODES.get(str(status), -1))
        points = record.image_points
        rows.detected.append(
            np.zeros((0, 2)) if points is None else np.array(points, dtype=float).reshape(-1, 2)
        )
        rows.desired.append(np.array(record.desired_image_points, dtype=float).reshape(-1, 2))
        if record.error is not None:
            rows.features.append((i, np.array(record.error, dtype=float).reshape(-1)))
        for key in ERROR_KEYS:
            value = float(getattr(record, key))
            if math.isfinite(value):
                rows.scalars[key].append((i, value))
        estimate = _estimate(record, self.info)
        if estimate is not None:
            rows.estimate.append((i, *estimate))
        if status != self._last_status:
            level = _STATUS_LEVELS.get(status, rr.TextLogLevel.WARN)
            rows.status.append((i, f"{self.info.controller}: {status}", level))
            self._last_status = status
        rows.n = i + 1

        if record.image is not None and step % self.image_every == 0:
            # The conversion copies the image, so the worker owns what it encodes.
            bgr = cv2.cvtColor(np.ascontiguousarray(record.image), cv2.COLOR_RGB2BGR)
            self._submit((self._encode_image, (step, sim_ns, log_ns, bgr)))
        if rows.n == self.batch_steps or now - rows.started >= self._batch_seconds:
            self._submit((self._send_rows, (rows,)))
            self._rows = self._new_rows()

    def _frame(self, record: StepRecord | None) -> None:
        """At the first step: frame the 3-D views on the camera and the target (the
        stream's first recorded run), re-sending the layout."""
        self._framed = True
        state = stream_state(self.stream)
        if state.frame is None and record is not None:
            state.frame = (
                tuple(float(v) for v in record.camera_position),
                tuple(float(v) for v in record.target_position),
            )
        if self._send_blueprint:
            self.stream.send_blueprint(
                blueprint(state.prefixes, frame=state.frame, joint_names=state.joint_names)
            )

    def close(self) -> None:
        """Send the buffered rows and images, and stop the worker thread; idempotent.

        :func:`close_stream` closes the stream's recorders that are still open, and
        recorders left open are closed at exit or when garbage-collected.

        Raises:
            RecordingError: The worker failed to encode or send something (raised once).
        """
        if getattr(self, "_closed", True):  # Also after an __init__ that raised.
            return
        if not self._framed:
            self._frame(None)
        self._closed = True
        OPEN_RECORDERS.discard(self)
        rows, self._rows = self._rows, self._new_rows()
        if threading.current_thread() is self._worker:
            # From __del__ after the worker ran the recorder's last queued job: nothing
            # else is queued, so send in place and let the thread end.
            _run_job(self._failed, (self._send_rows, (rows,)))
            self._jobs.put(None)
            return
        self._submit((self._send_rows, (rows,)))  # Also sends the last images.
        self._jobs.put(None)
        self._worker.join()
        if self._failed and not self._reported:
            self._raise_failure()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # A finalizer has nobody to raise to.
            pass

    # ------------------------------------------------------------------ worker

    def _submit(self, job) -> None:
        """Queue a job for the worker, waiting while the queue is full (never drops)."""
        self._jobs.put(job)

    def _raise_failure(self) -> None:
        self._reported = True
        error = self._failed[0]
        raise RecordingError(f"recording failed: {type(error).__name__}: {error}") from error

    def _encode_image(self, step: int, sim_ns: int, log_ns: int, bgr: np.ndarray) -> None:
        """Encode one image; it is sent with the rows of its batch."""
        ok, jpeg = self._imencode(".jpg", bgr, self._encode)
        if ok:
            self._images.append((step, sim_ns, log_ns, jpeg.tobytes()))

    def _send_images(self) -> None:
        """Send the encoded images so far as one chunk."""
        images, self._images = self._images, []
        if not images:
            return
        self.stream.send_columns(
            self.image,
            indexes=[
                rr.TimeColumn("step", sequence=[im[0] for im in images]),
                rr.TimeColumn(
                    "sim_time", duration=np.array([im[1] for im in images], dtype="timedelta64[ns]")
                ),
                rr.TimeColumn(
                    "log_time", timestamp=np.array([im[2] for im in images], dtype="datetime64[ns]")
                ),
            ],
            columns=rr.EncodedImage.columns(
                blob=[im[3] for im in images], media_type=["image/jpeg"] * len(images)
            ),
        )

    def _send_rows(self, rows: Rows) -> None:
        """Send buffered rows and the images encoded so far: one chunk per entity."""
        self._send_images()
        self._send_row_chunks(rows)

    def _rolling_step_time(self, law_us: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """[median, p90] of the last :data:`STEP_TIME_WINDOW` step times at each row,
        shape (rows, 2), and which rows have at least :data:`STEP_TIME_MIN_SAMPLES` of
        them (a median of the first one or two steps is just their spikes). Called in
        send order."""
        history = np.concatenate([self._law_tail, law_us])
        n, tail = len(law_us), len(self._law_tail)
        out = np.empty((n, 2))
        full = np.zeros(n, dtype=bool)
        for i in range(n):
            end = tail + i + 1
            window = history[max(0, end - STEP_TIME_WINDOW) : end]
            out[i] = np.percentile(window, (50.0, 90.0))
            full[i] = self._law_seen + i + 1 >= STEP_TIME_MIN_SAMPLES
        self._law_seen += n
        self._law_tail = history[-(STEP_TIME_WINDOW - 1) :] if STEP_TIME_WINDOW > 1 else history[:0]
        return out, full

    def _send_row_chunks(self, rows: Rows) -> None:
        n = rows.n
        if n == 0:
            return
        send, r = self.stream.send_columns, self.root
        every = rows.indexes(slice(0, n))

        # Camera: pose, overlays.
        send(
            self.camera,
            every,
            rr.Transform3D.columns(translation=rows.camera_t[:n], mat3x3=rows.camera_r[:n]),
        )
        send(f"{self.image}/detected", every, points_column(rows.detected))
        send(f"{self.image}/desired", every, points_column(rows.desired))

        # 3-D scene.
        for b, path in enumerate(self.body_paths):
            send(
                path,
                every,
                rr.Transform3D.columns(
                    translation=rows.body_t[:n, b], quaternion=xyzw(rows.body_q[:n, b])
                ),
            )
        send(self.target, every, self.info.target.rerun_centres(rows.target[:n]))
        if rows.estimate:
            at = [i for i, _, _ in rows.estimate]
            send(
                f"{self.target}_estimate",
                rows.indexes(at),
                self.info.target.rerun_estimates(
                    np.stack([c for _, c, _ in rows.estimate]),
                    np.stack([q for _, _, q in rows.estimate]),
                ),
            )

        # Errors (only the rows where they are defined).
        if rows.features:
            at = [i for i, _ in rows.features]
            values = np.stack([e for _, e in rows.features])
            send(f"{r}/errors/features", rows.indexes(at), rr.Scalars.columns(scalars=values))
        for key, pairs in rows.scalars.items():
            if pairs:
                at = [i for i, _ in pairs]
                values = np.array([v for _, v in pairs])
                scaled = values * _ERROR_SCALES.get(key, 1.0)
                send(
                    f"{r}/errors/{_ERROR_ENTITIES[key]}",
                    rows.indexes(at),
                    rr.Scalars.columns(scalars=scaled),
                )
                if key in _LOG_LABELS:
                    logs = np.log10(np.maximum(scaled, LOG_FLOOR_PX))
                    send(
                        f"{r}/errors/log10/{_ERROR_ENTITIES[key]}",
                        rows.indexes(at),
                        rr.Scalars.columns(scalars=logs),
                    )

        # Joints: [q, q_min, q_max] and [qdot_cmd, qdot, -qdot_max, qdot_max] per row.
        ones = np.ones(n)
        for j, path in enumerate(self.joint_paths):
            lo, hi = self._q_bounds[j]
            vmax = self._qdot_max[j]
            position = np.column_stack([rows.q[:n, j], lo * ones, hi * ones])
            velocity = np.column_stack(
                [rows.qdot_cmd[:n, j], rows.qdot[:n, j], -vmax * ones, vmax * ones]
            )
            send(f"{path}/position", every, rr.Scalars.columns(scalars=position))
            send(f"{path}/velocity", every, rr.Scalars.columns(scalars=velocity))

        # Law.
        send(f"{r}/law/step_time_us", every, rr.Scalars.columns(scalars=rows.law_us[:n]))
        rolling, full = self._rolling_step_time(rows.law_us[:n])
        if full.any():  # Rows with too few samples (the run's first steps) are left out.
            at = [int(i) for i in np.flatnonzero(full)]
            for k, key in enumerate(("median_us", "p90_us")):
                send(
                    f"{r}/law/step_time_rolling/{key}",
                    rows.indexes(at),
                    rr.Scalars.columns(scalars=rolling[full, k]),
                )
        send(f"{r}/law/status_code", every, rr.Scalars.columns(scalars=rows.status_code[:n]))
        if rows.status:
            send(
                f"{r}/law/status",
                rows.indexes([i for i, _, _ in rows.status]),
                rr.TextLog.columns(
                    text=[text for _, text, _ in rows.status],
                    level=[level for _, _, level in rows.status],
                ),
            )


def _estimate(record: StepRecord, info: RunInfo):
    """The target's pose as the detection the law was given says
    (:meth:`~qp_servo.targets.base.Target.estimated_pose`), in the world frame through
    the camera's true pose: (centre (3,), quaternion xyzw), or None. Beside the true
    target, it shows what the law believes."""
    observation = record.observation
    detection = None if observation is None else observation.detection
    if detection is None:
        return None
    pose = info.target.estimated_pose(detection, info.intrinsics)
    if pose is None:
        return None
    rot_c, t_c = pose
    rotation = np.asarray(record.camera_rotation) @ rot_c
    centre = np.asarray(record.camera_rotation) @ t_c + np.asarray(record.camera_position)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, rotation.ravel())
    return centre, xyzw(quat)
