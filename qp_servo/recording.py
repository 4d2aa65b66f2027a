"""Rerun recordings of closed-loop runs.

A :class:`Recorder` is an observer of :meth:`qp_servo.sim.ClosedLoop.run`: it logs each
:class:`~qp_servo.step_record.StepRecord` to an explicit :class:`rerun.RecordingStream`
(never the global one, so several recorders and streams can live side by side) on two
timelines, ``step`` (sequence) and ``sim_time`` (duration, s): one row per step and
entity, sent in batches of steps (``send_columns``) with the JPEG encoding on a worker
thread; :meth:`Recorder.close` (or :func:`close_stream`) sends the last ones.

Entity paths, under ``R = /{prefix}`` (or the root when there is no prefix)::

    R/info                                TextDocument (static): controller, law, camera...
    R/world                               ViewCoordinates RIGHT_HAND_Z_UP (static)
    R/world/scene/{geom}                  world-fixed geoms (pedestal...), static
    R/world/arm/{link}                    Transform3D of the body, every step
    R/world/arm/{link}/{geom}             the body's geoms, static, in the body frame
    R/world/target                        Ellipsoids3D, the sphere (radius 0.05 m)
    R/world/camera                        Transform3D of the optical frame, every step
    R/world/camera/image                  Pinhole (static) + EncodedImage (JPEG)
    R/world/camera/image/detected         Points2D, measured image points (empty if lost)
    R/world/camera/image/desired          Points2D, desired image points
    R/errors/features                     Scalars, e = s - s*, one named series per feature
    R/errors/mae_px                       Scalars (only when defined)
    R/errors/center_error_px              Scalars (only when defined)
    R/errors/depth_error_m                Scalars (only when defined)
    R/joints/{j}/position                 Scalars [q, q_min, q_max] (rad)
    R/joints/{j}/velocity                 Scalars [qdot_cmd, qdot, -qdot_max, qdot_max] (rad/s)
    R/law/step_time_us                    Scalars, the law's computation time
    R/law/status_code                     Scalars, :data:`STATUS_CODES` (-1: other)
    R/law/status                          TextLog, at the first step and on every change

Sinks: :func:`open_stream` (file, spawned viewer, gRPC URL; validated before the run),
:func:`close_stream`. Parallel runs write one temporary ``.rrd`` each (``open_stream(
rrd=tmp)`` in the worker) and :func:`merge_recordings` joins them into one recording.
"""

from __future__ import annotations

import atexit
import math
import os
import queue
import shutil
import socket
import sys
import threading
import time
import warnings
import weakref
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import urlsplit

import cv2
import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from rerun.chunk import LazyChunkStream, RrdReader

from .arm import JOINT_NAMES
from .exceptions import QpServoError
from .step_record import RunInfo, StepRecord

#: Radius of the target sphere in the recordings, m.
TARGET_RADIUS_M = 0.05
#: Port of a viewer started by ``spawn``.
SPAWN_PORT = 9876
#: Solver status words and their code in ``law/status_code`` (anything else is -1).
STATUS_CODES: dict[str, int] = {"ok": 0, "relaxed": 1, "lost": 2, "fallback": 3}

_CONNECT_SCHEMES = {"rerun": 443, "rerun+https": 443, "rerun+http": 80}
_CONNECT_TIMEOUT_S = 1.0
_FLUSH_TIMEOUT_S = 60.0

#: Steps of rows a :class:`Recorder` keeps before sending them (one chunk per entity).
BATCH_STEPS = 100
#: ... or wall time since the first kept row, in s, unless the stream only writes a file
#: (bounds a viewer's lag, as Rerun's own batching does for logged rows).
BATCH_SECONDS = 0.2
#: Jobs (images to encode, batches to send) waiting for a recorder's worker thread;
#: the loop waits when the queue is full.
_QUEUE_SIZE = 4

_ERROR_KEYS = ("mae_px", "center_error_px", "depth_error_m")
_ERROR_LABELS = ("MAE (px)", "centre error (px)", "depth error (m)")
_STATUS_LEVELS = {"ok": rr.TextLogLevel.INFO, "fallback": rr.TextLogLevel.ERROR}

_DETECTED_COLOR = (40, 220, 60)
_DESIRED_COLOR = (255, 200, 0)
_LIMIT_COLOR = (200, 60, 60)
_TARGET_COLOR = (217, 13, 13)


class RecordingError(QpServoError):
    """A recording sink that cannot be used (unwritable file, unreachable viewer...)."""


# --------------------------------------------------------------------------- paths


def entity_root(prefix: str = "") -> str:
    """The root entity of a run: ``/{prefix}`` (escaped), or ``""`` for no prefix."""
    return f"/{rr.escape_entity_path_part(prefix)}" if prefix else ""


@dataclass
class _StreamState:
    """What this module knows about a stream it opened or recorded to."""

    rrd: Path | None = None
    live: bool = True  # False for a stream that only writes a file (no viewer).
    prefixes: list[str] = field(default_factory=list)


# Keyed by the stream itself (weakly): which prefixes record to it, so that each new
# Recorder re-sends a blueprint with all of them, and which file to check on close.
_STREAMS: weakref.WeakKeyDictionary[rr.RecordingStream, _StreamState] = weakref.WeakKeyDictionary()


# Recorders not closed yet: close_stream closes those of its stream, and the rest are
# closed at exit (before Rerun's own exit handler flushes the streams).
_OPEN_RECORDERS: weakref.WeakSet[Recorder] = weakref.WeakSet()


def _close_open_recorders() -> None:
    for recorder in list(_OPEN_RECORDERS):
        try:
            recorder.close()
        except RecordingError as exc:
            warnings.warn(f"closing a recorder at exit: {exc}", RuntimeWarning, stacklevel=1)


atexit.register(_close_open_recorders)


def _state(stream: rr.RecordingStream) -> _StreamState:
    state = _STREAMS.get(stream)
    if state is None:
        state = _STREAMS[stream] = _StreamState()
    return state


# --------------------------------------------------------------------------- recorder


def _xyzw(wxyz: np.ndarray) -> np.ndarray:
    """MuJoCo (w, x, y, z) quaternions to Rerun's (x, y, z, w)."""
    q = np.asarray(wxyz, dtype=float)
    return q[..., [1, 2, 3, 0]]


def _rgba8(rgba: np.ndarray) -> list[int]:
    return [int(round(255 * float(np.clip(c, 0.0, 1.0)))) for c in rgba]


def _geom_archetype(model: mujoco.MjModel, gid: int):
    """A Rerun primitive for a MuJoCo geom in its body frame, or None (planes, meshes...)."""
    gtype = int(model.geom_type[gid])
    size = np.asarray(model.geom_size[gid], dtype=float)
    pos = np.asarray(model.geom_pos[gid], dtype=float)
    quat = model.geom_quat[gid]
    xyzw = [_xyzw(quat)]
    matid = int(model.geom_matid[gid])
    rgba = model.mat_rgba[matid] if matid >= 0 else model.geom_rgba[gid]
    color = [_rgba8(rgba)]
    g = mujoco.mjtGeom
    if gtype == g.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(
            centers=[pos], half_sizes=[[size[0]] * 3], colors=color, fill_mode="solid"
        )
    if gtype == g.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(
            centers=[pos], half_sizes=[size[:3]], quaternions=xyzw, colors=color, fill_mode="solid"
        )
    if gtype == g.mjGEOM_BOX:
        return rr.Boxes3D(
            centers=[pos], half_sizes=[size[:3]], quaternions=xyzw, colors=color, fill_mode="solid"
        )
    if gtype in (g.mjGEOM_CAPSULE, g.mjGEOM_CYLINDER):
        radius, half = size[0], size[1]
        if gtype == g.mjGEOM_CYLINDER:
            return rr.Cylinders3D(
                centers=[pos],
                lengths=[2 * half],
                radii=[radius],
                quaternions=xyzw,
                colors=color,
                fill_mode="solid",
            )
        # Rerun capsules start at their translation and run along local +z.
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, np.asarray(quat, dtype=float))
        start = pos - half * rot.reshape(3, 3)[:, 2]
        return rr.Capsules3D(
            translations=[start],
            lengths=[2 * half],
            radii=[radius],
            quaternions=xyzw,
            colors=color,
            fill_mode="solid",
        )
    return None


def _geom_name(model: mujoco.MjModel, gid: int, index: int) -> str:
    name = model.geom(gid).name
    return rr.escape_entity_path_part(name) if name else f"geom{index}"


class _Rows:
    """The rows of up to ``capacity`` control steps, held column by column until sent."""

    def __init__(self, capacity: int, nbodies: int, njoints: int) -> None:
        self.n = 0
        self.started = 0.0  # perf_counter() at the first row.
        self.step = np.empty(capacity, dtype=np.int64)
        self.sim_ns = np.empty(capacity, dtype=np.int64)
        self.log_ns = np.empty(capacity, dtype=np.int64)
        self.camera_t = np.empty((capacity, 3))
        self.camera_r = np.empty((capacity, 3, 3))
        self.body_t = np.empty((capacity, nbodies, 3))
        self.body_q = np.empty((capacity, nbodies, 4))  # MuJoCo (w, x, y, z).
        self.target = np.empty((capacity, 3))
        self.q = np.empty((capacity, njoints))
        self.qdot = np.empty((capacity, njoints))
        self.qdot_cmd = np.empty((capacity, njoints))
        self.law_us = np.empty(capacity)
        self.status_code = np.empty(capacity)
        self.detected: list[np.ndarray] = []
        self.desired: list[np.ndarray] = []
        # Sparse series: (row, value) of the rows where they are defined.
        self.features: list[tuple[int, np.ndarray]] = []
        self.scalars: dict[str, list[tuple[int, float]]] = {key: [] for key in _ERROR_KEYS}
        self.status: list[tuple[int, str, str]] = []

    def indexes(self, rows: slice | list[int]) -> list[rr.TimeColumn]:
        """The ``step``, ``sim_time`` and ``log_time`` columns of ``rows``."""
        return [
            rr.TimeColumn("step", sequence=self.step[rows]),
            rr.TimeColumn("sim_time", duration=self.sim_ns[rows].astype("timedelta64[ns]")),
            rr.TimeColumn("log_time", timestamp=self.log_ns[rows].astype("datetime64[ns]")),
        ]


def _points_column(points: list[np.ndarray]) -> rr.ComponentColumnList:
    """A Points2D positions column with one row (of any length, maybe 0) per array."""
    lengths = np.array([len(p) for p in points], dtype=np.int64)
    flat = np.concatenate(points) if points else np.zeros((0, 2))
    return rr.Points2D.columns(positions=flat).partition(lengths)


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
    ) -> None:
        if int(image_every) != image_every or image_every < 1:
            raise RecordingError(f"image_every must be an integer >= 1 (got {image_every!r})")
        if int(jpeg_quality) != jpeg_quality or not 1 <= jpeg_quality <= 100:
            raise RecordingError(
                f"jpeg_quality must be an integer in 1..100 (got {jpeg_quality!r})"
            )
        bodies = np.asarray(arm_bodies, dtype=int).reshape(-1)
        if bodies.size and (bodies.min() < 1 or bodies.max() >= model.nbody):
            raise RecordingError(f"arm body ids must be in 1..{model.nbody - 1} (got {bodies})")
        self.stream = stream
        self.info = info
        self.prefix = prefix
        self.image_every = int(image_every)
        self.jpeg_quality = int(jpeg_quality)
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
        self._closed = True  # Until the worker runs.
        self._failed: list[BaseException] = []  # The worker's error, if any.
        self._reported = False
        self._jobs: queue.Queue = queue.Queue(maxsize=_QUEUE_SIZE)
        self._images: list[tuple[int, int, int, bytes]] = []  # Encoded, not yet sent.
        self._log_static(model, bodies)
        state = _state(stream)
        if prefix not in state.prefixes:
            state.prefixes.append(prefix)
        self._batch_seconds = BATCH_SECONDS if state.live else math.inf
        if send_blueprint:
            stream.send_blueprint(blueprint(state.prefixes))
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
        _OPEN_RECORDERS.add(self)

    def _new_rows(self) -> _Rows:
        return _Rows(BATCH_STEPS, len(self.body_paths), len(self.joint_paths))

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
            arch = _geom_archetype(model, int(gid))
            if arch is not None:
                log(f"{self.world}/scene/{_geom_name(model, int(gid), index)}", arch, static=True)
            index += 1
        for body, path in zip(bodies, self.body_paths, strict=True):
            for i, gid in enumerate(np.flatnonzero(model.geom_bodyid == body)):
                arch = _geom_archetype(model, int(gid))
                if arch is not None:
                    log(f"{path}/{_geom_name(model, int(gid), i)}", arch, static=True)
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
            rr.Points2D.from_fields(colors=[_DETECTED_COLOR], radii=[3.0], draw_order=[20.0]),
            static=True,
        )
        log(
            f"{self.image}/desired",
            rr.Points2D.from_fields(colors=[_DESIRED_COLOR], radii=[4.0], draw_order=[10.0]),
            static=True,
        )
        log(
            self.target,
            rr.Ellipsoids3D.from_fields(
                half_sizes=[[TARGET_RADIUS_M] * 3], colors=[_TARGET_COLOR], fill_mode="solid"
            ),
            static=True,
        )
        names = [f"{name}: e[{f}]" for f in info.feature_names]
        log(f"{r}/errors/features", rr.SeriesLines(names=names), static=True)
        for key, label in zip(_ERROR_KEYS, _ERROR_LABELS, strict=True):
            log(f"{r}/errors/{key}", rr.SeriesLines(names=f"{name}: {label}"), static=True)
        for j, path in zip(info.joint_names, self.joint_paths, strict=True):
            log(
                f"{path}/position",
                rr.SeriesLines(
                    names=[f"{name}: q {j}", "q_min", "q_max"],
                    colors=[(60, 120, 220), _LIMIT_COLOR, _LIMIT_COLOR],
                    widths=[2.0, 1.0, 1.0],
                ),
                static=True,
            )
            log(
                f"{path}/velocity",
                rr.SeriesLines(
                    names=[f"{name}: qdot_cmd {j}", "qdot measured", "-qdot_max", "qdot_max"],
                    colors=[(60, 120, 220), (120, 120, 120), _LIMIT_COLOR, _LIMIT_COLOR],
                    widths=[2.0, 1.0, 1.0, 1.0],
                ),
                static=True,
            )
        log(f"{r}/law/step_time_us", rr.SeriesLines(names=f"{name}: law step (us)"), static=True)
        log(f"{r}/law/status_code", rr.SeriesPoints(names=f"{name}: status code"), static=True)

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
        rows.status_code[i] = float(STATUS_CODES.get(status, -1))
        points = record.image_points
        rows.detected.append(
            np.zeros((0, 2)) if points is None else np.array(points, dtype=float).reshape(-1, 2)
        )
        rows.desired.append(np.array(record.desired_image_points, dtype=float).reshape(-1, 2))
        if record.error is not None:
            rows.features.append((i, np.array(record.error, dtype=float).reshape(-1)))
        for key in _ERROR_KEYS:
            value = float(getattr(record, key))
            if math.isfinite(value):
                rows.scalars[key].append((i, value))
        if status != self._last_status:
            level = _STATUS_LEVELS.get(status, rr.TextLogLevel.WARN)
            rows.status.append((i, f"{self.info.controller}: {status}", level))
            self._last_status = status
        rows.n = i + 1

        if record.image is not None and step % self.image_every == 0:
            # The conversion copies the image, so the worker owns what it encodes.
            bgr = cv2.cvtColor(np.ascontiguousarray(record.image), cv2.COLOR_RGB2BGR)
            self._submit((self._encode_image, (step, sim_ns, log_ns, bgr)))
        if rows.n == BATCH_STEPS or now - rows.started >= self._batch_seconds:
            self._submit((self._send_rows, (rows,)))
            self._rows = self._new_rows()

    def close(self) -> None:
        """Send the buffered rows and images, and stop the worker thread; idempotent.

        :func:`close_stream` closes the stream's recorders that are still open, and
        recorders left open are closed at exit or when garbage-collected.

        Raises:
            RecordingError: The worker failed to encode or send something (raised once).
        """
        if getattr(self, "_closed", True):  # Also after an __init__ that raised.
            return
        self._closed = True
        _OPEN_RECORDERS.discard(self)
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
        ok, jpeg = cv2.imencode(".jpg", bgr, self._encode)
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

    def _send_rows(self, rows: _Rows) -> None:
        """Send buffered rows and the images encoded so far: one chunk per entity."""
        self._send_images()
        self._send_row_chunks(rows)

    def _send_row_chunks(self, rows: _Rows) -> None:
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
        send(f"{self.image}/detected", every, _points_column(rows.detected))
        send(f"{self.image}/desired", every, _points_column(rows.desired))

        # 3-D scene.
        for b, path in enumerate(self.body_paths):
            send(
                path,
                every,
                rr.Transform3D.columns(
                    translation=rows.body_t[:n, b], quaternion=_xyzw(rows.body_q[:n, b])
                ),
            )
        send(self.target, every, rr.Ellipsoids3D.columns(centers=rows.target[:n]))

        # Errors (only the rows where they are defined).
        if rows.features:
            at = [i for i, _ in rows.features]
            values = np.stack([e for _, e in rows.features])
            send(f"{r}/errors/features", rows.indexes(at), rr.Scalars.columns(scalars=values))
        for key, pairs in rows.scalars.items():
            if pairs:
                at = [i for i, _ in pairs]
                values = np.array([v for _, v in pairs])
                send(f"{r}/errors/{key}", rows.indexes(at), rr.Scalars.columns(scalars=values))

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


# --------------------------------------------------------------------------- blueprint


def _run_views(root: str, name: str, compact: bool = False) -> rrb.Container:
    """The layout of one run rooted at ``root``."""
    image = rrb.Spatial2DView(origin=f"{root}/world/camera/image", name=f"{name}: camera")
    scene = rrb.Spatial3DView(origin=f"{root}/world", name=f"{name}: 3-D")
    pixel = rrb.TimeSeriesView(
        origin=f"{root}/errors",
        contents=[f"{root}/errors/mae_px", f"{root}/errors/center_error_px"],
        name=f"{name}: pixel errors",
    )
    if compact:
        return rrb.Vertical(image, pixel, scene, row_shares=[2, 1, 2], name=name)
    features = rrb.TimeSeriesView(origin=f"{root}/errors/features", name=f"{name}: feature errors")
    depth = rrb.TimeSeriesView(origin=f"{root}/errors/depth_error_m", name=f"{name}: depth error")
    positions = rrb.Grid(
        *[
            rrb.TimeSeriesView(origin=f"{root}/joints/{j}/position", name=f"{j} (rad)")
            for j in JOINT_NAMES
        ],
        grid_columns=3,
        name="joint positions",
    )
    velocities = rrb.Grid(
        *[
            rrb.TimeSeriesView(origin=f"{root}/joints/{j}/velocity", name=f"{j} (rad/s)")
            for j in JOINT_NAMES
        ],
        grid_columns=3,
        name="joint velocities",
    )
    law = rrb.Vertical(
        rrb.TimeSeriesView(origin=f"{root}/law/step_time_us", name="law step time (us)"),
        rrb.TimeSeriesView(origin=f"{root}/law/status_code", name="status code"),
        rrb.TextLogView(origin=f"{root}/law/status", name="status"),
        name="law",
    )
    errors = rrb.Vertical(pixel, features, depth, name="errors")
    return rrb.Horizontal(
        rrb.Vertical(image, scene, row_shares=[1, 1]),
        rrb.Tabs(errors, positions, velocities, law, active_tab=0),
        column_shares=[1, 1],
        name=name,
    )


_IMAGE_SUFFIX = "/world/camera/image"


def blueprint(prefixes: Sequence[str]) -> rrb.Blueprint:
    """The viewer layout for runs recorded under ``prefixes`` (``[""]`` for one bare run).

    One run: camera image with the detected/desired points, the 3-D scene, and tabs of
    error, joint position, joint velocity and law plots. Several runs: a tab with one
    column per controller (image, pixel errors, 3-D), a tab overlaying every
    controller's errors and step time, and one full tab per controller.
    """
    prefixes = list(dict.fromkeys(prefixes)) or [""]
    panels = (rrb.TimePanel(timeline="sim_time"), rrb.BlueprintPanel(state="collapsed"))
    if len(prefixes) == 1:
        p = prefixes[0]
        return rrb.Blueprint(_run_views(entity_root(p), p or "run"), *panels)
    roots = [(p, entity_root(p)) for p in prefixes]
    side_by_side = rrb.Horizontal(
        *[_run_views(root, p or "run", compact=True) for p, root in roots],
        name="side by side",
    )

    def overlay(key: str, title: str) -> rrb.TimeSeriesView:
        return rrb.TimeSeriesView(contents=[f"{root}/{key}" for _, root in roots], name=title)

    comparison = rrb.Vertical(
        overlay("errors/mae_px", "MAE (px)"),
        overlay("errors/center_error_px", "centre error (px)"),
        overlay("errors/depth_error_m", "depth error (m)"),
        overlay("law/step_time_us", "law step time (us)"),
        name="comparison",
    )
    tabs = [_run_views(root, p or "run") for p, root in roots]
    return rrb.Blueprint(rrb.Tabs(side_by_side, comparison, *tabs, active_tab=0), *panels)


_layout = blueprint  # For functions whose ``blueprint`` argument shadows the name.


# --------------------------------------------------------------------------- sinks


def check_rrd_path(rrd: str | os.PathLike) -> Path:
    """Check that a recording file can be written (without leaving a file behind).

    Raises:
        RecordingError: The path is a directory, its directory is missing or not
            writable, or the file cannot be opened for writing.
    """
    path = Path(rrd).expanduser()
    if path.is_dir():
        raise RecordingError(f"cannot write recording {path}: it is a directory")
    parent = path.parent
    if not parent.exists():
        raise RecordingError(f"cannot write recording {path}: directory {parent} does not exist")
    if not parent.is_dir():
        raise RecordingError(f"cannot write recording {path}: {parent} is not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise RecordingError(f"cannot write recording {path}: directory {parent} is not writable")
    existed = path.exists()
    try:
        with path.open("ab"):
            pass
    except OSError as exc:
        raise RecordingError(f"cannot write recording {path}: {exc.strerror or exc}") from None
    if not existed:
        path.unlink(missing_ok=True)
    return path


def check_connect_url(url: str, timeout_s: float = _CONNECT_TIMEOUT_S) -> tuple[str, int]:
    """Check that a viewer/server URL (``rerun+http://HOST:PORT/proxy``) accepts TCP.

    Rerun connects lazily (a wrong URL only shows as warnings later), so this opens
    and closes a TCP connection to ``HOST:PORT`` with a short timeout. A URL without a
    port uses its scheme's standard port (443 for ``rerun://``/``rerun+https://``, 80 for
    ``rerun+http://``).

    Returns:
        ``(host, port)``.

    Raises:
        RecordingError: Malformed URL or nothing listening there.
    """
    try:
        parts = urlsplit(url)
        port = parts.port
    except ValueError as exc:
        raise RecordingError(f"invalid viewer URL {url!r}: {exc}") from None
    if parts.scheme not in _CONNECT_SCHEMES or not parts.hostname:
        raise RecordingError(
            f"invalid viewer URL {url!r} (expected rerun+http://HOST:PORT/proxy, "
            "rerun+https://... or rerun://...)"
        )
    host = parts.hostname
    port = port if port is not None else _CONNECT_SCHEMES[parts.scheme]
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            pass
    except OSError as exc:
        reason = exc.strerror or str(exc) or type(exc).__name__
        raise RecordingError(
            f"cannot reach a Rerun viewer at {url} ({host}:{port}: {reason})"
        ) from None
    return host, port


def _port_open(host: str, port: int, timeout_s: float = 0.3) -> bool:
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            return True
    except OSError:
        return False


def _rerun_executable() -> str | None:
    beside = Path(sys.executable).parent / ("rerun.exe" if os.name == "nt" else "rerun")
    return str(beside) if beside.is_file() else shutil.which("rerun")


def validate_sinks(
    *, rrd: str | os.PathLike | None = None, spawn: bool = False, connect: str | None = None
) -> None:
    """Check the sinks of :func:`open_stream` without opening anything.

    For a spawned viewer, checks that the ``rerun`` executable exists and, unless a
    viewer already listens on :data:`SPAWN_PORT`, that there is a display (Linux).

    Raises:
        RecordingError: For the first unusable sink.
    """
    if rrd is not None:
        check_rrd_path(rrd)
    if connect is not None:
        check_connect_url(connect)
    if spawn and not _port_open("127.0.0.1", SPAWN_PORT):
        if _rerun_executable() is None:
            raise RecordingError("cannot spawn a Rerun viewer: no `rerun` executable found")
        if sys.platform.startswith("linux") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
        ):
            raise RecordingError(
                "cannot spawn a Rerun viewer: no display (DISPLAY/WAYLAND_DISPLAY unset); "
                "record to a file with --rrd or --connect to a running viewer"
            )


def open_stream(
    application_id: str,
    *,
    rrd: str | os.PathLike | None = None,
    spawn: bool = False,
    connect: str | None = None,
    recording_id: str | None = None,
) -> rr.RecordingStream | None:
    """A recording stream writing to the given sinks, or None when there is none.

    Every sink is checked first (:func:`validate_sinks`), so a bad one fails before
    any run. Several sinks may be combined (e.g. a file and a viewer).

    Args:
        application_id: Rerun application id (the viewer groups blueprints by it).
        rrd: Write an ``.rrd`` file here.
        spawn: Start a local viewer (port :data:`SPAWN_PORT`) and stream to it.
        connect: Stream to a viewer or server at this URL
            (``rerun+http://HOST:PORT/proxy``).
        recording_id: Optional recording id (default: a fresh one).

    Raises:
        RecordingError: An unwritable file, an unreachable URL, a viewer that cannot
            be spawned.
    """
    if rrd is None and not spawn and connect is None:
        return None
    validate_sinks(rrd=rrd, spawn=spawn, connect=connect)
    stream = rr.RecordingStream(application_id, recording_id=recording_id)
    sinks: list = []
    state = _state(stream)
    if rrd is not None:
        state.rrd = Path(rrd).expanduser()
        sinks.append(rr.FileSink(str(state.rrd)))
    if spawn:
        url = f"rerun+http://127.0.0.1:{SPAWN_PORT}/proxy"
        if not _port_open("127.0.0.1", SPAWN_PORT):
            try:
                rr.spawn(
                    port=SPAWN_PORT,
                    connect=False,
                    executable_path=_rerun_executable(),
                    recording=stream,
                )
            except Exception as exc:  # The bindings raise plain RuntimeErrors.
                raise RecordingError(f"cannot spawn a Rerun viewer: {exc}") from None
            if not _port_open("127.0.0.1", SPAWN_PORT, timeout_s=1.0):
                raise RecordingError(
                    f"cannot spawn a Rerun viewer: nothing listens on port {SPAWN_PORT}"
                )
        if url != connect:
            sinks.append(rr.GrpcSink(url))
    if connect is not None:
        sinks.append(rr.GrpcSink(connect))
    state.live = spawn or connect is not None
    try:
        stream.set_sinks(*sinks)
    except (RuntimeError, ValueError) as exc:
        raise RecordingError(f"cannot open the recording sinks: {exc}") from None
    return stream


def close_stream(stream: rr.RecordingStream | None) -> None:
    """Flush and close a stream from :func:`open_stream`; None is a no-op.

    First closes the stream's recorders that are still open (:meth:`Recorder.close`:
    their last rows and images). For a file sink, waits until the file is complete
    (footer written) and checks that it reads back.

    Raises:
        RecordingError: A recorder failed, or the file is missing or incomplete after
            closing (the stream is closed in any case).
    """
    if stream is None:
        return
    state = _STREAMS.pop(stream, None)
    failure: RecordingError | None = None
    for recorder in [r for r in list(_OPEN_RECORDERS) if r.stream is stream]:
        try:
            recorder.close()
        except RecordingError as exc:
            failure = failure or exc
    stream.flush(timeout_sec=_FLUSH_TIMEOUT_S)
    stream.disconnect()  # Closes the sinks; the file sink writes its footer.
    if failure is not None:
        raise failure
    if state is not None and state.rrd is not None:
        try:
            reader = RrdReader(state.rrd)
            if not reader.recordings():
                raise ValueError("no recording in the file")
            reader.store()  # Needs the footer/manifest: fails on a truncated file.
        except (OSError, ValueError, RuntimeError) as exc:
            raise RecordingError(f"recording {state.rrd} is incomplete: {exc}") from None


def merge_recordings(
    parts: Sequence[str | os.PathLike],
    out: str | os.PathLike | rr.RecordingStream,
    application_id: str,
    blueprint: rrb.Blueprint | None = None,
) -> list[str]:
    """Merge several ``.rrd`` files (e.g. one per worker process) into one recording.

    The recording data of every part (its first recording store) is re-sent to one
    stream, with the parts' own blueprints and recording properties left out, then
    ``blueprint`` is sent (by default the layout of :func:`blueprint` for the prefixes
    found in the parts). The parts should use distinct prefixes. Uses
    ``rerun.chunk.RrdReader`` and ``RecordingStream.send_chunks``.

    Args:
        parts: The part files.
        out: Output ``.rrd`` path (written and closed here), or an open stream (e.g.
            from :func:`open_stream`, left open: close it with :func:`close_stream`).
        application_id: Application id of the merged recording (for a path ``out``).
        blueprint: The layout to send with the merged recording.

    Returns:
        The run prefixes found in the parts, in order.

    Raises:
        RecordingError: A missing/unreadable part or an unwritable output.
    """
    readers = []
    for part in parts:
        try:
            reader = RrdReader(part)
            if not reader.recordings():
                raise ValueError("no recording in the file")
        except (OSError, ValueError, RuntimeError) as exc:
            raise RecordingError(f"cannot read recording part {part}: {exc}") from None
        readers.append(reader)
    if isinstance(out, rr.RecordingStream):
        stream, own = out, False
    else:
        stream, own = open_stream(application_id, rrd=out), True
    assert stream is not None
    prefixes = list(dict.fromkeys(p for reader in readers for p in _recorded_prefixes(reader)))
    stream.send_blueprint(blueprint if blueprint is not None else _layout(prefixes))
    streams = [reader.stream().drop(content="/__properties/**") for reader in readers]
    if streams:
        stream.send_chunks(LazyChunkStream.merge(*streams) if len(streams) > 1 else streams[0])
    if own:
        close_stream(stream)
    return prefixes


def _recorded_prefixes(reader: RrdReader) -> list[str]:
    """Prefixes of the runs in a recording, from its manifest (their camera image paths)."""
    try:
        lines = reader.store().summary().splitlines()
    except (OSError, ValueError, RuntimeError):
        return []
    prefixes = []
    for line in lines:
        path = line.split()[0] if line.strip() else ""
        if path.endswith(_IMAGE_SUFFIX):
            prefixes.append(path[: -len(_IMAGE_SUFFIX)].lstrip("/").replace("\\", ""))
    return list(dict.fromkeys(prefixes))
