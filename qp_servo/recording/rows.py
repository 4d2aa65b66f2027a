"""The rows a :class:`~.recorder.Recorder` keeps between two sends, column by column."""

from __future__ import annotations

import numpy as np
import rerun as rr

ERROR_KEYS = ("mae_px", "center_error_px", "depth_error_m")


class Rows:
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
        self.q = np.empty((capacity, njoints))  # Unwrapped (JointAxes.unwrap).
        self.qdot = np.empty((capacity, njoints))
        self.qdot_cmd = np.empty((capacity, njoints))
        self.ratio = np.empty(capacity)  # max |qdot_cmd| / qdot_max.
        self.law_us = np.empty(capacity)
        self.status_code = np.empty(capacity)
        self.detected: list[np.ndarray] = []
        self.desired: list[np.ndarray] = []
        # Sparse series: (row, value) of the rows where they are defined.
        self.features: list[tuple[int, np.ndarray]] = []
        self.scalars: dict[str, list[tuple[int, float]]] = {key: [] for key in ERROR_KEYS}
        self.status: list[tuple[int, str, str]] = []
        # Failure events: (row, text, level) for the log, (row, kind, error key, y) markers.
        self.events: list[tuple[int, str, str]] = []
        self.markers: list[tuple[int, str, str, float]] = []
        # The QP's internals: (row, limit) where its rows are active / it was dropped,
        # (row, px) of the visibility margin left.
        self.active: list[tuple[int, str]] = []
        self.dropped: list[tuple[int, str]] = []
        self.margin: list[tuple[int, float]] = []
        # A marker's pose estimated from the detection: (row, centre (3,), quat xyzw).
        self.estimate: list[tuple[int, np.ndarray, np.ndarray]] = []
        # The first measured image points, if this batch has them.
        self.start: tuple[int, np.ndarray] | None = None

    def indexes(self, rows: slice | list[int]) -> list[rr.TimeColumn]:
        """The ``step``, ``sim_time`` and ``log_time`` columns of ``rows``."""
        return [
            rr.TimeColumn("step", sequence=self.step[rows]),
            rr.TimeColumn("sim_time", duration=self.sim_ns[rows].astype("timedelta64[ns]")),
            rr.TimeColumn("log_time", timestamp=self.log_ns[rows].astype("datetime64[ns]")),
        ]


def points_column(points: list[np.ndarray]) -> rr.ComponentColumnList:
    """A Points2D positions column with one row (of any length, maybe 0) per array."""
    lengths = np.array([len(p) for p in points], dtype=np.int64)
    flat = np.concatenate(points) if points else np.zeros((0, 2))
    return rr.Points2D.columns(positions=flat).partition(lengths)
