"""Tests of the Rerun recordings (qp_servo.recording).

Recordings are read back with Rerun's own reader (``rerun.chunk.RrdReader``: chunks as
Arrow record batches) and checked with the ``rerun rrd verify`` command. The recorder
sends its rows in batches from a worker thread: the batching tests check that no step
is lost, doubled or altered whatever the batch size, and how the worker is closed.
A stream that only writes a file keeps at most ``FILE_IMAGE_RATE_HZ`` images per
simulated second: the tests that check every image pass ``file_image_rate_hz=None``.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import gc
import math
import multiprocessing
import os
import socket
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import cv2
import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from qp_servo import recording
from qp_servo.exceptions import QpServoError
from qp_servo.laws.base import LIMIT_NAMES
from qp_servo.laws.presets import make_factory
from qp_servo.laws.status import LawStatus
from qp_servo.loop.simulated_loop import SimulatedLoop
from qp_servo.palette import color_at, controller_colors, tint
from qp_servo.recording import (
    EVENTS,
    STATUS_CODES,
    Recorder,
    RecordingError,
    blueprint,
    check_connect_url,
    close_stream,
    merge_recordings,
    open_stream,
)
from qp_servo.recording.blueprints import Framing, RunLayout, decade_range, zero_based_range
from qp_servo.recording.styles import COMPONENT_COLORS
from qp_servo.scenario import load_scenario
from qp_servo.scene.contract import load_scene

APP = "qp_servo_test"
WIDTH, HEIGHT = 320, 240


def _scenario(duration_s: float = 1.0):
    return load_scenario("circle").with_overrides(
        duration_s=duration_s, kinematic=True, width=WIDTH, height=HEIGHT
    )


def record_run(path: Path, preset: str, prefix: str = "", duration_s: float = 1.0, **kwargs):
    """Run ``preset`` on the short circle, recorded to ``path``; returns (result, info)."""
    loop = SimulatedLoop(_scenario(duration_s), make_factory(preset))
    try:
        stream = open_stream(APP, rrd=str(path))
        info = loop.info(preset)
        recorder = Recorder(stream, info, loop.model, loop.arm_bodies, prefix=prefix, **kwargs)
        result = loop.run(observers=[recorder], keep_images=True)
        close_stream(stream)
    finally:
        loop.close()
    return result, info


def _worker(path: str, preset: str) -> dict:
    """A compare-style worker process: one controller, its own temporary .rrd."""
    result, _ = record_run(Path(path), preset, prefix=preset, duration_s=0.5)
    return result.metrics


class Recording:
    """A recording read back: per entity, its static components and its temporal rows."""

    def __init__(self, path: Path) -> None:
        self.reader = RrdReader(path)
        self.static: dict[str, dict[str, object]] = defaultdict(dict)
        rows: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
        for chunk in self.reader.stream():
            batch = chunk.to_record_batch()
            names = [
                f.name
                for f in batch.schema
                if f.name not in ("log_time",) and not f.name.startswith("rerun.controls")
            ]
            columns = {n: batch.column(n).to_pylist() for n in names}
            if chunk.is_static:
                for name, values in columns.items():
                    self.static[chunk.entity_path][name] = values[-1]
                continue
            for name, values in columns.items():
                rows[chunk.entity_path][name].extend(values)
        # Temporal rows of each entity, sorted by step: component -> list of row values.
        self.temporal: dict[str, dict[str, list]] = {}
        for entity, cols in rows.items():
            order = np.argsort(cols["step"], kind="stable")
            self.temporal[entity] = {n: [v[i] for i in order] for n, v in cols.items()}

    @property
    def entities(self) -> set[str]:
        return set(self.static) | set(self.temporal)

    def steps(self, entity: str) -> list[int]:
        return self.temporal[entity]["step"]

    def scalars(self, entity: str) -> np.ndarray:
        """The entity's Scalars rows, shape (rows, n)."""
        return np.array(self.temporal[entity]["Scalars:scalars"], dtype=float)


def _view_origins(reader: RrdReader) -> set[str]:
    """Space origins and content queries of the views of the (last) blueprint in a
    recording file."""
    origins = set()
    for chunk in reader.stream(store=reader.blueprints()[-1]):
        batch = chunk.to_record_batch()
        if "ViewBlueprint:space_origin" in batch.schema.names:
            origins.update(o[0] for o in batch.column("ViewBlueprint:space_origin").to_pylist())
        if "ViewContents:query" in batch.schema.names:
            for queries in batch.column("ViewContents:query").to_pylist():
                origins.update(q.removeprefix("+ ").strip() for q in queries or [])
    return origins


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "qp.rrd"
    result, info = record_run(path, "qp")
    return path, result, info, Recording(path)


def _rerun_exe() -> str:
    exe = Path(sys.executable).parent / ("rerun.exe" if os.name == "nt" else "rerun")
    if not exe.is_file():
        pytest.skip(f"no rerun executable next to {sys.executable}")
    return str(exe)


def _verify(path: Path) -> None:
    proc = subprocess.run(
        [_rerun_exe(), "rrd", "verify", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "verified without error" in proc.stdout + proc.stderr


# --------------------------------------------------------------------------- one run


EXPECTED = [
    "/info",
    "/world",
    "/world/scene/pedestal",
    *[f"/world/arm/link{i}" for i in range(1, 7)],
    "/world/arm/link1/geom0",
    "/world/arm/link6/eye_body",
    "/world/target",
    "/world/camera",
    "/world/camera/image",
    "/world/camera/image/detected",
    "/world/camera/image/desired",
    "/errors/features",
    "/errors/symlog/sphere_radii",
    "/errors/mae_px",
    "/errors/center_error_px",
    "/errors/depth_error_cm",
    "/errors/log10/mae_px",
    "/errors/log10/center_error_px",
    "/errors/log10/depth_error_cm",
    *[f"/joints/j{i}/{kind}" for i in range(1, 7) for kind in ("position", "velocity")],
    "/law/step_time_us",
    "/law/step_time_rolling/median_us",
    "/law/step_time_rolling/p90_us",
    "/law/status_code",
    "/law/status",
    "/law/visibility_margin_px",
    *[f"/law/{kind}/{limit}" for kind in ("active", "relaxed") for limit in LIMIT_NAMES],
    *[f"/events/{e}/{k}" for e in ("mae_px", "center_error_px", "depth_error_cm") for k in EVENTS],
    "/command/ratio",
    "/world/camera_path",
    "/world/target_path",
    "/world/camera/image/key",
    "/image_plane/frame",
    "/image_plane/desired",
    "/image_plane/start",
    "/image_plane/paths",
    "/image_plane/key",
    "/key",
]


def test_expected_entities(run) -> None:
    _, _, _, rec = run
    missing = [e for e in EXPECTED if e not in rec.entities]
    assert not missing, f"missing entities: {missing}"


def test_one_entry_per_step(run) -> None:
    _, result, _, rec = run
    n = result.metrics["steps"]
    assert n == 50
    for entity in (
        "/world/camera/image/detected",
        "/world/camera/image/desired",
        "/world/camera",
        "/world/target",
        "/world/arm/link3",
        "/joints/j2/position",
        "/command/ratio",
        "/law/step_time_us",
    ):
        assert rec.steps(entity) == list(range(n)), entity
    # A file keeps 10 images per simulated second: every 5th step at 50 Hz.
    every = round(50.0 / recording.FILE_IMAGE_RATE_HZ)
    assert rec.steps("/world/camera/image") == list(range(0, n, every))
    # sim_time is a duration timeline (ns) at k / rate.
    sim_ns = np.array(rec.temporal["/world/camera"]["sim_time"], dtype="timedelta64[ns]")
    assert np.allclose(sim_ns.astype(np.int64) * 1e-9, np.arange(n) * 0.02, atol=1e-9)


def test_images_are_jpegs_of_the_camera(run) -> None:
    _, _, _, rec = run
    image = rec.temporal["/world/camera/image"]
    assert set(map(tuple, image["EncodedImage:media_type"])) == {("image/jpeg",)}
    blob = np.array(image["EncodedImage:blob"][0][0], dtype=np.uint8)
    decoded = cv2.imdecode(blob, cv2.IMREAD_COLOR)
    assert decoded.shape == (HEIGHT, WIDTH, 3)
    # The red sphere is in view: some strongly red pixels (BGR).
    red = (decoded[..., 2] > 150) & (decoded[..., 1] < 80) & (decoded[..., 0] < 80)
    assert red.sum() > 50


def test_series_equal_the_metrics(run) -> None:
    _, result, _, rec = run
    m = result.metrics
    entities = {"mae_px": "mae_px", "center_error_px": "center_error_px"}
    entities["depth_error_m"] = "depth_error_cm"
    for key, entity in entities.items():
        scale = 100.0 if entity.endswith("_cm") else 1.0  # The depth is recorded in cm.
        values = rec.scalars(f"/errors/{entity}")[:, 0] / scale
        assert values.size > 0 and np.all(np.isfinite(values))
        assert float(np.mean(values)) == pytest.approx(m[key], rel=1e-9), key
        half = m["steps"] // 2
        steps = np.array(rec.steps(f"/errors/{entity}"))
        assert float(np.mean(values[steps >= half])) == pytest.approx(m[f"{key}_steady"], rel=1e-9)
    law_us = rec.scalars("/law/step_time_us")[:, 0]
    assert float(np.median(law_us)) == pytest.approx(m["step_time_us_median"], rel=1e-9)
    # Rolling median and p90 of the last 25 steps, from the 5th step on (batches of 100
    # steps by default: the window also spans batches in test_batches_keep_every_step).
    for key, q in (("median_us", 50.0), ("p90_us", 90.0)):
        entity = f"/law/step_time_rolling/{key}"
        steps = rec.steps(entity)
        assert steps == list(range(4, m["steps"]))
        want = [np.percentile(law_us[max(0, k - 24) : k + 1], q) for k in steps]
        assert np.allclose(rec.scalars(entity)[:, 0], want)
    # log10 series of the errors (px, and cm for the depth).
    log_mae = rec.scalars("/errors/log10/mae_px")[:, 0]
    assert np.allclose(log_mae, np.log10(np.maximum(rec.scalars("/errors/mae_px")[:, 0], 1e-3)))
    codes = rec.scalars("/law/status_code")[:, 0]
    assert int(np.sum(codes == STATUS_CODES["lost"])) == m["target_lost_steps"]


def test_features_and_points(run) -> None:
    _, _, info, rec = run
    names = rec.static["/errors/features"]["SeriesLines:names"]
    # The sphere features are s = P0 / R: errors in sphere radii.
    assert names == [f"qp: e[{f}] (sphere radii)" for f in info.feature_names]
    errors = rec.scalars("/errors/features")
    assert errors.shape[1] == len(info.feature_names)
    detected = rec.temporal["/world/camera/image/detected"]["Points2D:positions"]
    desired = rec.temporal["/world/camera/image/desired"]["Points2D:positions"]
    assert all(len(d) == len(desired[0]) > 0 for d in detected)
    # Desired points are fixed; the detected ones converge towards them.
    assert all(d == desired[0] for d in desired)
    first = np.abs(np.subtract(detected[0], desired[0])).mean()
    last = np.abs(np.subtract(detected[-1], desired[-1])).mean()
    assert last < first
    # Points are in image pixels (same 2-D space as the image).
    pts = np.array(detected).reshape(-1, 2)
    assert np.all((pts >= 0) & (pts <= [WIDTH, HEIGHT]))


def test_joints_and_limits(run) -> None:
    _, _, info, rec = run
    for i, j in enumerate(info.joint_names):
        pos = rec.scalars(f"/joints/{j}/position")
        vel = rec.scalars(f"/joints/{j}/velocity")
        assert pos.shape == (50, 3) and vel.shape == (50, 4)
        assert np.allclose(pos[:, 1], info.q_min[i]) and np.allclose(pos[:, 2], info.q_max[i])
        assert np.allclose(vel[:, 2], -info.qdot_max[i]) and np.allclose(
            vel[:, 3], info.qdot_max[i]
        )
        assert np.all(np.abs(vel[:, 0]) <= info.qdot_max[i] + 1e-9)
    q0 = [rec.scalars(f"/joints/{j}/position")[0, 0] for j in info.joint_names]
    assert np.allclose(q0, load_scene("sphere_tracking").home)  # The home keyframe.


def test_static_scene(run) -> None:
    _, _, info, rec = run
    pinhole = rec.static["/world/camera/image"]
    assert pinhole["Pinhole:resolution"] == [[WIDTH, HEIGHT]]
    k = np.array(pinhole["Pinhole:image_from_camera"][0]).reshape(3, 3).T  # Column-major.
    intr = info.intrinsics
    assert np.allclose(k, [[intr.f, 0, intr.cx], [0, intr.f, intr.cy], [0, 0, 1]], rtol=1e-6)
    assert "Capsules3D:lengths" in rec.static["/world/arm/link1/geom0"]
    assert "Boxes3D:half_sizes" in rec.static["/world/arm/link6/eye_body"]
    target = rec.static["/world/target"]["Ellipsoids3D:half_sizes"]
    assert np.allclose(target, 0.05)
    status = rec.temporal["/law/status"]["TextLog:text"]
    assert status[0] == ["qp: ok"]


def test_blueprint_is_in_the_file(run) -> None:
    path, _, _, _ = run
    reader = RrdReader(path)
    assert len(reader.blueprints()) == 1
    views = _view_origins(reader)
    assert {"/world/camera/image", "/world", "/image_plane"} <= views
    assert {"/errors/symlog/sphere_radii", "/errors/log10/mae_px", "/command/ratio"} <= views


def _columns(archetype: str, *names: str) -> frozenset[str]:
    return frozenset(f"{archetype}:{n}" for n in names)


_LINES = (_columns("SeriesLines", "colors", "names", "widths"), _columns("Scalars", "scalars"))
_POINTS = _columns("SeriesPoints", "colors", "marker_sizes", "markers", "names")
#: Steps where there is something to mark (an event, a limit's active rows): none on
#: the short circle, but the entity's style is there.
_MARKS = (_POINTS, frozenset())
_CAPSULE = _columns("Capsules3D", "colors", "fill_mode", "lengths", "quaternions", "radii")
_CAPSULE |= _columns("Capsules3D", "translations")
_CYLINDER = _columns("Cylinders3D", "centers", "colors", "fill_mode", "lengths", "quaternions")
_CYLINDER |= _columns("Cylinders3D", "radii")
_POSE = (frozenset(), _columns("Transform3D", "quaternion", "translation"))
_STATIC_POINTS = _columns("Points2D", "colors", "radii")
#: Every entity of the short qp run on the Puma (the ``run`` fixture) and its component
#: columns: (static, per step). A column or entity that a change drops or adds shows
#: here; ``/events/log`` is written only where there are events (none on this run).
SCHEMA: dict[str, tuple[frozenset[str], frozenset[str]]] = {
    "/info": (
        _columns("TextDocument", "media_type", "text")
        | frozenset(RunLayout().as_values()),  # The layout facts (rr.AnyValues).
        frozenset(),
    ),
    "/key": (_columns("TextDocument", "media_type", "text"), frozenset()),
    "/world": (_columns("ViewCoordinates", "xyz"), frozenset()),
    "/world/scene/pedestal": (_CYLINDER, frozenset()),
    **{f"/world/arm/link{i}": _POSE for i in range(1, 7)},
    "/world/arm/link1/geom0": (_CAPSULE, frozenset()),
    "/world/arm/link2/geom0": (_CAPSULE, frozenset()),
    "/world/arm/link2/geom1": (_CYLINDER, frozenset()),
    "/world/arm/link3/geom0": (_CYLINDER, frozenset()),
    "/world/arm/link3/geom1": (_CAPSULE, frozenset()),
    "/world/arm/link5/geom0": (
        _columns("Ellipsoids3D", "centers", "colors", "fill_mode", "half_sizes"),
        frozenset(),
    ),
    "/world/arm/link6/eye_body": (
        _columns("Boxes3D", "centers", "colors", "fill_mode", "half_sizes", "quaternions"),
        frozenset(),
    ),
    "/world/arm/link6/geom0": (_CYLINDER, frozenset()),
    "/world/target": (
        _columns("Ellipsoids3D", "colors", "fill_mode", "half_sizes"),
        _columns("Ellipsoids3D", "centers"),
    ),
    "/world/target_path": (
        _columns("LineStrips3D", "colors", "radii"),
        _columns("LineStrips3D", "strips"),
    ),
    "/world/camera": (frozenset(), _columns("Transform3D", "mat3x3", "translation")),
    "/world/camera_path": (
        _columns("LineStrips3D", "colors", "radii"),
        _columns("LineStrips3D", "strips"),
    ),
    "/world/camera/image": (
        _columns("Pinhole", "camera_xyz", "image_from_camera", "image_plane_distance")
        | _columns("Pinhole", "resolution"),
        _columns("EncodedImage", "blob", "media_type"),
    ),
    "/world/camera/image/detected": (
        _STATIC_POINTS | _columns("Points2D", "draw_order"),
        _columns("Points2D", "positions"),
    ),
    "/world/camera/image/desired": (
        _STATIC_POINTS | _columns("Points2D", "draw_order"),
        _columns("Points2D", "positions"),
    ),
    "/world/camera/image/key": (
        _STATIC_POINTS | _columns("Points2D", "draw_order", "labels", "positions", "show_labels"),
        frozenset(),
    ),
    "/image_plane/frame": (_columns("Boxes2D", "centers", "colors", "half_sizes"), frozenset()),
    "/image_plane/desired": (
        _STATIC_POINTS | _columns("Points2D", "draw_order", "positions"),
        frozenset(),
    ),
    "/image_plane/start": (_STATIC_POINTS, _columns("Points2D", "positions")),
    "/image_plane/paths": (
        _columns("LineStrips2D", "colors", "radii"),
        _columns("LineStrips2D", "strips"),
    ),
    "/image_plane/key": (
        _STATIC_POINTS | _columns("Points2D", "labels", "positions", "show_labels"),
        frozenset(),
    ),
    "/errors/features": _LINES,
    "/errors/symlog/sphere_radii": _LINES,
    **{f"/errors/{e}": _LINES for e in ("mae_px", "center_error_px", "depth_error_cm")},
    **{f"/errors/log10/{e}": _LINES for e in ("mae_px", "center_error_px", "depth_error_cm")},
    **{
        f"/events/{e}/{k}": _MARKS
        for e in ("mae_px", "center_error_px", "depth_error_cm")
        for k in EVENTS
    },
    "/command/ratio": _LINES,
    **{f"/joints/j{i}/{kind}": _LINES for i in range(1, 7) for kind in ("position", "velocity")},
    "/law/step_time_us": _LINES,
    "/law/step_time_rolling/median_us": _LINES,
    "/law/step_time_rolling/p90_us": _LINES,
    "/law/status_code": (_POINTS, _columns("Scalars", "scalars")),
    "/law/status": (frozenset(), _columns("TextLog", "level", "text")),
    **{f"/law/{kind}/{limit}": _MARKS for kind in ("active", "relaxed") for limit in LIMIT_NAMES},
    "/law/visibility_margin_px": _LINES,
}


def _recorded_columns(rec: Recording) -> dict[str, tuple[frozenset[str], frozenset[str]]]:
    """Per entity of a recording (but Rerun's own properties): its static and its
    per-step component columns."""
    timelines = {"step", "sim_time"}
    return {
        entity: (
            frozenset(rec.static.get(entity, {})),
            frozenset(rec.temporal.get(entity, {})) - timelines,
        )
        for entity in rec.entities
        if not entity.startswith("/__properties")
    }


def test_every_entity_and_its_columns(run) -> None:
    """The run records exactly the entities of SCHEMA, each with exactly its columns."""
    _, _, _, rec = run
    recorded = _recorded_columns(rec)
    assert sorted(set(SCHEMA) - set(recorded)) == [], "entities not recorded"
    assert sorted(set(recorded) - set(SCHEMA)) == [], "entities not in SCHEMA"
    wrong = {e: (recorded[e], SCHEMA[e]) for e in SCHEMA if recorded[e] != SCHEMA[e]}
    assert not wrong, f"columns (recorded, expected): {wrong}"


def _shown(reader: RrdReader) -> tuple[set[str], set[str]]:
    """The entities the views of a recording's (last) layout show: those named in their
    queries and the origins whose whole subtree they show (``$origin/**``)."""
    named, subtrees = set(), set()
    origins: dict[str, str] = {}
    queries: dict[str, list[str]] = {}
    for chunk in reader.stream(store=reader.blueprints()[-1]):
        batch = chunk.to_record_batch()
        view = chunk.entity_path.split("/")[2] if chunk.entity_path.startswith("/view/") else ""
        if "ViewBlueprint:space_origin" in batch.schema.names:
            origins[view] = batch.column("ViewBlueprint:space_origin").to_pylist()[-1][0]
        if "ViewContents:query" in batch.schema.names:
            queries[view] = batch.column("ViewContents:query").to_pylist()[-1]
    for view, query in queries.items():
        for expression in query:
            if expression.startswith("- "):
                continue
            path = expression.removeprefix("+ ").strip()
            if path == "$origin/**":
                subtrees.add(origins[view])
            else:
                named.add(path)
    return named, subtrees


def test_the_layout_and_the_recording_name_the_same_entities(run) -> None:
    """Every entity a view of the layout names is recorded (or is the parent of recorded
    ones), and every recorded entity is in a view but those listed: a dropped entity or
    a view left without its data shows here."""
    _, _, _, rec = run
    named, subtrees = _shown(rec.reader)
    entities = set(_recorded_columns(rec))

    def recorded(path: str) -> bool:
        return path in entities or any(e.startswith(path.rstrip("/") + "/") for e in entities)

    # The events log is written at the first event (none on this run).
    assert sorted(p for p in named | subtrees if not recorded(p)) == ["/events/log"]
    shown = {
        e
        for e in entities
        if e in named
        or any(e.startswith(n + "/") for n in named)
        or any(e == o or e.startswith(o.rstrip("/") + "/") for o in subtrees)
    }
    # In no view of one run: its facts, the key (a comparison's tab shows it), the linear
    # errors (the views plot their log10) and the raw step time (its rolling median).
    assert entities - shown == {
        "/info",
        "/key",
        "/errors/features",
        "/errors/mae_px",
        "/errors/center_error_px",
        "/errors/depth_error_cm",
        "/law/step_time_us",
    }


def test_rrd_verify(run) -> None:
    path, _, _, _ = run
    _verify(path)


def test_image_every_and_no_images(tmp_path) -> None:
    """Without ``image_every`` a file keeps at most 10 images per simulated second
    (every 5th step at 50 Hz); an ``image_every`` given is obeyed (1: every step)."""
    path = tmp_path / "sparse.rrd"
    record_run(path, "paper-a", duration_s=0.4, jpeg_quality=50)
    rec = Recording(path)
    assert rec.steps("/world/camera/image") == [0, 5, 10, 15]
    assert len(rec.steps("/world/camera/image/detected")) == 20
    given = tmp_path / "every.rrd"
    record_run(given, "paper-a", duration_s=0.4, image_every=1)
    assert Recording(given).steps("/world/camera/image") == list(range(20))
    with pytest.raises(RecordingError, match="image_every"):
        Recorder(None, None, None, np.array([]), image_every=0)  # type: ignore[arg-type]
    with pytest.raises(RecordingError, match="jpeg_quality"):
        Recorder(None, None, None, np.array([]), jpeg_quality=101)  # type: ignore[arg-type]


# --------------------------------------------------------------------------- batching


@pytest.fixture(scope="module")
def records():
    """The StepRecords (with images) of a 1 s qp run, and what a Recorder needs."""
    loop = SimulatedLoop(_scenario(), make_factory("qp"))
    kept: list = []
    try:
        loop.run(observers=[kept.append], keep_images=True)
    finally:
        loop.close()
    return kept, loop.info("qp"), loop.model, loop.arm_bodies


def _replay(stream, records, info, model, bodies, **kwargs) -> Recorder:
    """A recorder fed ``records``; every image kept unless ``kwargs`` say otherwise."""
    kwargs.setdefault("file_image_rate_hz", None)
    recorder = Recorder(stream, info, model, bodies, **kwargs)
    for record in records:
        recorder(record)
    return recorder


def _check_complete(rec: Recording, records) -> None:
    """One row per step for every per-step entity, each equal to its record."""
    steps = [r.step for r in records]
    for entity in (
        "/world/camera",
        "/world/camera/image",
        "/world/camera/image/detected",
        "/world/camera/image/desired",
        "/world/target",
        *[f"/world/arm/link{i}" for i in range(1, 7)],
        *[f"/joints/j{i}/{kind}" for i in range(1, 7) for kind in ("position", "velocity")],
        "/law/step_time_us",
        "/law/status_code",
    ):
        assert rec.steps(entity) == steps, entity
    law = rec.scalars("/law/step_time_us")[:, 0]
    assert np.array_equal(law, [r.law_time_us for r in records])
    q = rec.scalars("/joints/j3/position")[:, 0]
    assert np.array_equal(q, [r.q[2] for r in records])


def test_transforms_are_the_records(tmp_path, records) -> None:
    kept, info, model, bodies = records
    path = tmp_path / "poses.rrd"
    stream = open_stream(APP, rrd=str(path))
    _replay(stream, kept, info, model, bodies).close()
    close_stream(stream)
    rec = Recording(path)
    cam = rec.temporal["/world/camera"]
    for k, record in enumerate(kept):
        assert np.allclose(cam["Transform3D:translation"][k][0], record.camera_position)
        mat = np.array(cam["Transform3D:mat3x3"][k][0]).reshape(3, 3).T  # Column-major.
        assert np.allclose(mat, record.camera_rotation, atol=1e-6)  # float32.
    link = rec.temporal["/world/arm/link4"]
    for k, record in enumerate(kept):
        assert np.allclose(link["Transform3D:translation"][k][0], record.body_positions[3])
        w, x, y, z = record.body_quaternions[3]
        assert np.allclose(link["Transform3D:quaternion"][k][0], [x, y, z, w], atol=1e-6)
    target = rec.temporal["/world/target"]["Ellipsoids3D:centers"]
    assert np.allclose([t[0] for t in target], [r.target_position for r in kept])
    # log_time is the wall clock of each step, as rr.log would have stamped it.
    stamps = np.concatenate(
        [
            c.to_record_batch().column("log_time").to_numpy().astype(np.int64)
            for c in rec.reader.stream()
            if c.entity_path == "/world/camera" and not c.is_static
        ]
    )
    assert stamps.size == len(kept) and np.all(np.diff(stamps) >= 0)
    assert abs(stamps[-1] - time.time_ns()) < 600e9


@pytest.mark.slow
@pytest.mark.parametrize("batch_steps", [1, 7, 100])
def test_batches_keep_every_step(tmp_path, records, batch_steps) -> None:
    """Rows sent in batches of any size (and the partial last one): no step lost or doubled."""
    kept, info, model, bodies = records
    path = tmp_path / "batches.rrd"
    stream = open_stream(APP, rrd=str(path))
    # Not closed: close_stream does it.
    _replay(stream, kept, info, model, bodies, batch_steps=batch_steps)
    close_stream(stream)
    rec = Recording(path)
    _check_complete(rec, kept)
    chunks = [c for c in rec.reader.stream() if c.entity_path == "/law/step_time_us"]
    assert sum(not c.is_static for c in chunks) == -(-len(kept) // batch_steps)
    # The rolling median's window spans batches: the same values whatever the batch size.
    law = rec.scalars("/law/step_time_us")[:, 0]
    steps = rec.steps("/law/step_time_rolling/median_us")
    want = [np.median(law[max(0, k - 24) : k + 1]) for k in steps]
    assert steps[0] == 4 and np.allclose(
        rec.scalars("/law/step_time_rolling/median_us")[:, 0], want
    )
    _assert_ranges_are_the_whole_runs(rec)
    _verify(path)


def _assert_ranges_are_the_whole_runs(rec: Recording) -> None:
    """The merge's fitted range of the log10 MAE is the whole run's (its chunks
    together): its lowest 1 % (and the floor) left out, its event markers kept."""
    from qp_servo.recording.merge import _framing

    floor = np.log10(recording.styles.LOG_FLOOR_PX)
    mae = rec.scalars("/errors/log10/mae_px")[:, 0]
    mae = mae[mae > floor + 1e-9]
    markers = [
        rec.scalars(e)[:, 0]
        for e, rows in rec.temporal.items()
        if e.startswith("/events/mae_px/") and "Scalars:scalars" in rows
    ]
    markers = np.concatenate([m[m > floor + 1e-9] for m in markers] + [np.zeros(0)])
    low = min([float(np.percentile(mae, 1))] + markers.tolist())
    high = max([float(mae.max())] + markers.tolist())
    framing = _framing([rec.reader], [""])
    assert framing.value_range("errors/log10/mae_px") == pytest.approx((low, high))


def test_live_stream_batches_by_time(tmp_path, records) -> None:
    """A stream with a viewer (not only a file) gets its rows at least every batch_seconds."""
    kept, info, model, bodies = records
    path = tmp_path / "live.rrd"
    stream = rr.RecordingStream(APP)  # Not from open_stream: assumed to feed a viewer.
    stream.save(str(path))
    _replay(stream, kept[:10], info, model, bodies, batch_seconds=0.0).close()
    stream.flush()
    stream.disconnect()
    rec = Recording(path)
    _check_complete(rec, kept[:10])
    chunks = [c for c in rec.reader.stream() if c.entity_path == "/law/step_time_us"]
    assert sum(not c.is_static for c in chunks) == 10


def test_lost_target_and_status_changes(tmp_path, records) -> None:
    kept, info, model, bodies = records
    lost = {5, 6, 7}
    edited = []
    for k, record in enumerate(kept[:12]):
        if k in lost:
            record = dataclasses.replace(
                record, image_points=None, error=None, mae_px=float("nan"), solver_status="lost"
            )
        elif k == 9:
            record = dataclasses.replace(record, solver_status="fallback", image=None)
        elif k == 3:
            record = dataclasses.replace(record, solver_status=LawStatus.HELD)
        edited.append(record)
    path = tmp_path / "lost.rrd"
    stream = open_stream(APP, rrd=str(path))
    _replay(stream, edited, info, model, bodies).close()
    close_stream(stream)
    rec = Recording(path)
    detected = rec.temporal["/world/camera/image/detected"]["Points2D:positions"]
    assert [len(p) == 0 for p in detected] == [k in lost for k in range(12)]
    kept_steps = [k for k in range(12) if k not in lost]
    assert rec.steps("/errors/features") == kept_steps
    assert rec.steps("/errors/mae_px") == kept_steps
    assert rec.steps("/world/camera/image") == [k for k in range(12) if k != 9]
    status = rec.temporal["/law/status"]
    assert rec.steps("/law/status") == [0, 3, 4, 5, 8, 9, 10]
    assert [t[0] for t in status["TextLog:text"]] == [
        "qp: ok",
        "qp: held",
        "qp: ok",
        "qp: lost",
        "qp: ok",
        "qp: fallback",
        "qp: ok",
    ]
    levels = ["INFO", "DEBUG", "INFO", "WARN", "INFO", "ERROR", "INFO"]
    assert [lv[0] for lv in status["TextLog:level"]] == levels
    # The codes are LawStatus.code: `held` has its own, distinct from every other.
    codes = rec.scalars("/law/status_code")[:, 0]
    words = ["lost" if k in lost else "fallback" if k == 9 else "ok" for k in range(12)]
    words[3] = "held"
    assert list(codes) == [LawStatus(w).code for w in words]
    assert len({s.code for s in LawStatus}) == len(LawStatus)
    # Failure events: lost at 5, found at 8, the solver failed at 9; logged with their
    # time and marked on the log10 plots where the curve is (the MAE's last value for
    # the loss, as its curve stops there).
    log = rec.temporal["/events/log"]
    texts = {k: t[0] for k, t in zip(log["step"], log["TextLog:text"], strict=True)}
    assert texts[5] == "qp: target lost at 0.10 s"
    assert texts[8] == "qp: target found at 0.16 s"
    assert texts[9] == "qp: solver failed at 0.18 s"
    mae = dict(
        zip(
            rec.steps("/errors/log10/mae_px"),
            rec.scalars("/errors/log10/mae_px")[:, 0],
            strict=True,
        )
    )
    assert rec.steps("/events/mae_px/lost") == [5]
    assert rec.scalars("/events/mae_px/lost")[0, 0] == pytest.approx(mae[4])
    assert rec.steps("/events/mae_px/found") == [8]
    assert rec.scalars("/events/mae_px/found")[0, 0] == pytest.approx(mae[8])
    assert rec.steps("/events/depth_error_cm/failed") == [9]
    # The image-plane path breaks where the target was lost: two strips per point.
    strips = rec.temporal["/image_plane/paths"]["LineStrips2D:strips"][-1]
    points = len(rec.temporal["/world/camera/image/detected"]["Points2D:positions"][0])
    assert len(strips) == 2 * points
    assert [len(x) for x in strips] == [5] * points + [4] * points


def test_close(tmp_path, records) -> None:
    kept, info, model, bodies = records
    stream = open_stream(APP, rrd=str(tmp_path / "close.rrd"))
    recorder = _replay(stream, kept[:3], info, model, bodies)
    recorder.close()
    recorder.close()  # Idempotent.
    assert not recorder._worker.is_alive()
    with pytest.raises(RecordingError, match="closed"):
        recorder(kept[3])
    close_stream(stream)
    assert Recording(tmp_path / "close.rrd").steps("/law/step_time_us") == [0, 1, 2]


def test_unclosed_recorder_is_closed_when_collected(tmp_path, records) -> None:
    """A recorder dropped without close() still sends its last rows (its thread lets go)."""
    kept, info, model, bodies = records
    path = tmp_path / "dropped.rrd"
    stream = open_stream(APP, rrd=str(path))
    recorder = _replay(stream, kept[:5], info, model, bodies)
    worker = recorder._worker
    del recorder
    gc.collect()
    worker.join(timeout=10)
    assert not worker.is_alive()
    stream.flush()
    stream.disconnect()
    rec = Recording(path)
    assert rec.steps("/world/camera/image") == rec.steps("/law/status_code") == [0, 1, 2, 3, 4]


def test_worker_failure_is_raised(tmp_path, records) -> None:
    kept, info, model, bodies = records

    def broken(*args, **kwargs):
        raise cv2.error("no encoder")

    stream = open_stream(APP, rrd=str(tmp_path / "broken.rrd"))
    recorder = Recorder(stream, info, model, bodies, encode=broken)
    with pytest.raises(RecordingError, match="no encoder"):
        for record in kept:
            recorder(record)
        time.sleep(0.5)
        recorder(kept[0])  # The error shows by the next call at the latest...
    with pytest.raises(RecordingError, match="no encoder"):
        recorder(kept[0])  # ... and stays.
    recorder.close()  # Already reported: no second raise.
    close_stream(stream)


def test_queue_is_bounded(tmp_path, records) -> None:
    """A slow worker makes the loop wait: nothing is dropped, the queue stays bounded."""
    kept, info, model, bodies = records
    seen: list[int] = []

    def slow(*args, **kwargs):
        time.sleep(0.02)
        seen.append(recorder._worker.pending())
        return cv2.imencode(*args, **kwargs)

    path = tmp_path / "slow.rrd"
    stream = open_stream(APP, rrd=str(path))
    recorder = Recorder(stream, info, model, bodies, encode=slow, file_image_rate_hz=None)
    for record in kept[:20]:
        recorder(record)
    recorder.close()
    close_stream(stream)
    assert max(seen) <= recording.QUEUE_SIZE
    assert Recording(path).steps("/world/camera/image") == list(range(20))


# --------------------------------------------------------------------------- sinks


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def test_no_sink_is_none() -> None:
    assert open_stream(APP) is None
    close_stream(None)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda d: d / "missing" / "run.rrd", "does not exist"),
        (lambda d: d, "is a directory"),
        (lambda d: Path("/proc/qp_servo_test.rrd"), "cannot write recording"),
    ],
    ids=["missing-dir", "is-dir", "unwritable-fs"],
)
def test_bad_rrd_raises_before_anything(tmp_path, make, message) -> None:
    path = make(tmp_path)
    if str(path).startswith("/proc") and not Path("/proc").is_dir():
        pytest.skip("no /proc")
    with pytest.raises(RecordingError, match=message) as exc:
        open_stream(APP, rrd=str(path))
    assert isinstance(exc.value, QpServoError)
    assert "\n" not in str(exc.value)
    assert not (tmp_path / "missing").exists()


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root writes anywhere")
def test_readonly_directory(tmp_path) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        with pytest.raises(RecordingError, match="not writable"):
            open_stream(APP, rrd=str(ro / "run.rrd"))
    finally:
        ro.chmod(0o700)


def test_unwritable_directory_as_seen_by_access(tmp_path) -> None:
    """The permission check itself (root passes any chmod, so a refusing check is given)."""
    with pytest.raises(RecordingError, match="not writable"):
        recording.check_rrd_path(tmp_path / "run.rrd", access=lambda path, mode: False)
    assert not (tmp_path / "run.rrd").exists()


def test_spawn_without_display_raises(monkeypatch) -> None:
    if recording.port_open("127.0.0.1", recording.SPAWN_PORT):
        pytest.skip("a viewer already listens on the spawn port")
    if not sys.platform.startswith("linux"):
        pytest.skip("the display check is Linux-only")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(RecordingError, match="spawn"):
        open_stream(APP, spawn=True)


def test_rrd_check_leaves_no_file(tmp_path) -> None:
    path = tmp_path / "ok.rrd"
    recording.validate_sinks(rrd=str(path))
    assert not path.exists()


def test_empty_recording_is_complete(tmp_path) -> None:
    path = tmp_path / "ok.rrd"
    stream = open_stream(APP, rrd=str(path))
    close_stream(stream)  # An empty but complete recording.
    assert path.is_file()
    _verify(path)


@pytest.mark.parametrize(
    "url",
    ["rerun+http://127.0.0.1:{port}/proxy", "garbage", "http://127.0.0.1:{port}/proxy"],
    ids=["unreachable", "no-scheme", "wrong-scheme"],
)
def test_bad_connect_raises_before_anything(url) -> None:
    url = url.format(port=_free_port())
    start = time.perf_counter()
    with pytest.raises(RecordingError) as exc:
        open_stream(APP, connect=url)
    assert time.perf_counter() - start < 5.0
    assert "\n" not in str(exc.value)


def test_connect_check_accepts_a_listening_port() -> None:
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen()
        port = server.getsockname()[1]
        assert check_connect_url(f"rerun+http://127.0.0.1:{port}/proxy") == ("127.0.0.1", port)


# --------------------------------------------------------------------------- several runs


def _views(container) -> list:
    """Every view below a container (views have an ``origin``, containers do not)."""
    found = []
    for child in container.contents:
        found.extend([child] if hasattr(child, "origin") else _views(child))
    return found


def test_blueprint_layouts() -> None:
    """One run: views of its own entities; several: a side-by-side tab, a comparison tab
    whose plots overlay every run, and one tab per run."""
    one = blueprint(["qp"]).root_container
    entities = [str(v.origin) + " " + str(v.contents) for v in _views(one)]
    assert entities and all("/qp" in e for e in entities)
    several = blueprint(["paper-a", "paper-b", "qp"]).root_container
    names = [str(c.name) for c in several.contents]
    assert names == ["side by side", "comparison", "paper-a", "paper-b", "qp"]
    # Every view of the comparison tab but the key overlays every run.
    views = _views(several.contents[1])
    runs = ("paper-a", "paper-b", "qp")
    assert len(views) == 9
    shared = [list(map(str, v.contents)) for v in views if str(v.origin) != "/key"]
    assert len(shared) == 8
    assert all(any(f"/{run}/" in e for e in o) for o in shared for run in runs)


@pytest.mark.slow
def test_two_recorders_share_one_stream(tmp_path) -> None:
    path = tmp_path / "shared.rrd"
    stream = open_stream(APP, rrd=str(path))
    metrics = {}
    for preset in ("paper-a", "qp"):
        loop = SimulatedLoop(_scenario(0.4), make_factory(preset))
        rec = Recorder(stream, loop.info(preset), loop.model, loop.arm_bodies, prefix=preset)
        metrics[preset] = loop.run(observers=[rec], keep_images=True).metrics
        loop.close()
    close_stream(stream)
    rec = Recording(path)
    for preset in ("paper-a", "qp"):
        assert rec.steps(f"/{preset}/world/camera/image") == list(range(0, 20, 5))
        mae = rec.scalars(f"/{preset}/errors/mae_px")[:, 0]
        assert float(np.mean(mae)) == pytest.approx(metrics[preset]["mae_px"], rel=1e-9)
    # Recorders of one stream take the palette's colours by their position.
    _assert_one_color_per_controller(rec, ["paper-a", "qp"])
    # Each new recorder re-sent the layout of every prefix of the stream so far.
    reader = RrdReader(path)
    layouts = []
    for store in reader.blueprints():
        origins = set()
        for chunk in reader.stream(store=store):
            batch = chunk.to_record_batch()
            if "ViewBlueprint:space_origin" in batch.schema.names:
                origins.update(o[0] for o in batch.column("ViewBlueprint:space_origin").to_pylist())
        layouts.append(origins)
    assert any({"/paper-a/world/camera/image", "/qp/world/camera/image"} <= o for o in layouts)
    _verify(path)


@pytest.mark.slow
def test_merge_parallel_parts(tmp_path) -> None:
    presets = ["paper-a", "qp"]
    parts = [str(tmp_path / f"part-{p}.rrd") for p in presets]
    ctx = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(max_workers=2, mp_context=ctx) as pool:
        metrics = list(pool.map(_worker, parts, presets))
    out = tmp_path / "merged.rrd"
    found = merge_recordings(parts, str(out), APP, blueprint(presets))
    assert found == presets
    rec = Recording(out)
    assert len(rec.reader.recordings()) == 1 and len(rec.reader.blueprints()) == 1
    assert {f"/{p}/world/camera/image" for p in presets} <= _view_origins(rec.reader)
    for preset, m in zip(presets, metrics, strict=True):
        assert f"/{preset}/world/arm/link1/geom0" in rec.entities
        assert rec.steps(f"/{preset}/world/camera/image") == list(range(0, 25, 5))
        mae = rec.scalars(f"/{preset}/errors/mae_px")[:, 0]
        assert float(np.mean(mae)) == pytest.approx(m["mae_px"], rel=1e-9)
    _assert_one_color_per_controller(rec, presets)
    # One set of recording properties, not one per part.
    assert sum(1 for e in rec.entities if e.startswith("/__properties")) == 1
    _verify(out)
    # Default layout from the prefixes found in the parts.
    out2 = tmp_path / "merged2.rrd"
    assert merge_recordings(parts, str(out2), APP) == presets
    _verify(out2)
    _assert_axes_fit_the_data(Recording(out2), presets)


def _axis_ranges(reader: RrdReader) -> list[tuple[float, float]]:
    """The y ranges set on the plots of the (last) blueprint in a recording file."""
    ranges = []
    for chunk in reader.stream(store=reader.blueprints()[-1]):
        batch = chunk.to_record_batch()
        if "ScalarAxis:range" in batch.schema.names:
            ranges += [tuple(r[0]) for r in batch.column("ScalarAxis:range").to_pylist() if r]
    return ranges


def _assert_axes_fit_the_data(rec: Recording, presets: list[str]) -> None:
    """The merged layout's plots have y ranges from the runs' data, in steps the viewer
    labels: the step time from 0 to just over m 10^k (m <= 4) over every run's median;
    each log10 error on whole decades holding every run's values but its lowest 1 %."""
    ranges = set(_axis_ranges(rec.reader))
    medians = [rec.scalars(f"/{p}/law/step_time_rolling/median_us")[:, 0] for p in presets]
    top = max(float(np.max(m)) for m in medians)
    steps = [r for r in ranges if r[0] == 0.0 and r[1] >= top]
    assert len(steps) == 1, ranges
    # A tenth of a step over m 10^k >= top, m <= 4: at most 4 steps of the axis.
    step = 10.0 ** np.ceil(np.log10(top / 4))
    multiple = steps[0][1] / step - 0.1
    assert multiple == pytest.approx(round(multiple)) and 1 <= round(multiple) <= 4
    assert (round(multiple) - 1) * step < top <= round(multiple) * step
    for series in ("mae_px", "center_error_px", "depth_error_cm"):
        values = [rec.scalars(f"/{p}/errors/log10/{series}")[:, 0] for p in presets]
        values = [v[v > np.log10(recording.styles.LOG_FLOOR_PX)] for v in values]
        high = max(float(np.max(v)) for v in values)
        low = min(float(np.percentile(v, 1)) for v in values)
        fitting = [
            r
            for r in ranges
            if r[0] == np.floor(low) and r[1] == max(np.ceil(high), np.floor(low) + 1)
        ]
        assert fitting, (series, low, high, ranges)


def test_value_ranges_and_their_axes() -> None:
    """Framing.with_values grows a series' range; the axes are labelled steps of it."""
    framing = Framing((0.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    assert framing.value_range("a") is None
    framing = framing.with_values("a", np.array([3.0, np.nan, -1.0]))
    framing = framing.with_values("a", np.array([7.5])).with_values("b", np.array([2.0]))
    assert framing.value_range("a") == (-1.0, 7.5) and framing.value_range("b") == (2.0, 2.0)
    assert framing.with_values("a", np.array([np.inf])) == framing  # Nothing finite.
    assert framing.including(np.zeros((1, 3)), end_s=2.0).values == framing.values
    assert decade_range(-2.7, 0.97) == (-3.0, 1.0)
    assert decade_range(1.0, 1.0) == (1.0, 2.0)  # Never an empty range.
    tops = [zero_based_range(h)[1] for h in (946.2, 1000.0, 1.2, 4.5, 0.03, 0.0)]
    assert tops == pytest.approx([1100.0, 1100.0, 2.1, 11.0, 0.031, 1.0])  # 4.5: 1 step of 10.
    assert all(zero_based_range(h)[0] == 0.0 for h in (946.2, 0.0))
    for bad in (lambda: zero_based_range(math.inf), lambda: decade_range(math.nan, 1.0)):
        with pytest.raises(ValueError, match="finite"):
            bad()


def _rgb(packed: int) -> tuple[int, int, int]:
    """Rerun's packed 0xRRGGBBAA colour as (r, g, b)."""
    return ((packed >> 24) & 255, (packed >> 16) & 255, (packed >> 8) & 255)


def _is_tint_of(color, base) -> bool:
    """``color`` is ``base`` mixed with white (same hue, lighter), within rounding."""
    widest = int(np.argmax([255 - b for b in base]))
    amount = (color[widest] - base[widest]) / max(255 - base[widest], 1)
    mixed = tint(base, amount)
    return 0.0 <= amount <= 1.0 and all(abs(a - b) <= 1 for a, b in zip(mixed, color, strict=True))


def _series_colors(rec: Recording, prefix: str) -> dict[str, tuple[int, int, int]]:
    """Series name -> colour of every line/point series of a run that names its controller."""
    out = {}
    for entity, components in rec.static.items():
        if not entity.startswith(f"/{prefix}/"):
            continue
        for kind in ("SeriesLines", "SeriesPoints"):
            names = components.get(f"{kind}:names")
            colors = components.get(f"{kind}:colors")
            if names is None:
                continue
            assert colors is not None and len(colors) == len(names), entity
            for name, packed in zip(names, colors, strict=True):
                out[name] = _rgb(packed)
    return out


def _assert_one_color_per_controller(rec: Recording, presets: list[str]) -> None:
    """Every series of a controller is in its colour (or a tint of it, for the series
    that only share a plot with the same controller's); controllers' colours differ;
    the colours are the palette's, by position, as in comparison.png."""
    bases = {}
    for preset in presets:
        colors = _series_colors(rec, preset)
        own = {n: c for n, c in colors.items() if n.startswith(f"{preset}: ")}
        assert len(own) > 20, own  # Errors, joints, law: every series is named.
        mae = own[f"{preset}: MAE (px)"]
        for quantity in (
            "centre error (px)",
            "depth error (cm)",
            "log10 MAE (log10 px)",
            "log10 centre error (log10 px)",
            "law step time (us)",
            "law step time, median (us)",
            "status code",
            "qdot j1 commanded (rad/s)",
            "q j1 (rad)",
            "max |qdot_cmd| / qdot_max (1)",
            "target lost (MAE)",
        ):
            assert own[f"{preset}: {quantity}"] == mae, quantity
        # The feature errors get distinct hues (one plot of one run); every other
        # series is the controller's colour or a tint of it.
        features = {n: c for n, c in own.items() if ": e[" in n}
        assert features and all(c in COMPONENT_COLORS for c in features.values())
        by_entity = [c for n, c in features.items() if "signed log" not in n]
        assert len(set(by_entity)) == len(by_entity)  # Distinct within the plot.
        others = {n: c for n, c in own.items() if n not in features}
        assert all(_is_tint_of(c, mae) for c in others.values()), others
        bases[preset] = mae
    assert len(set(bases.values())) == len(presets)
    assert bases == {p: color_at(i) for i, p in enumerate(presets)}
    assert bases == controller_colors(presets)


def test_merge_bad_part(tmp_path) -> None:
    bad = tmp_path / "bad.rrd"
    bad.write_bytes(b"not a recording")
    with pytest.raises(RecordingError, match="cannot read recording part"):
        merge_recordings([str(bad)], str(tmp_path / "out.rrd"), APP)
    with pytest.raises(RecordingError):
        merge_recordings([str(tmp_path / "absent.rrd")], str(tmp_path / "out.rrd"), APP)


def test_rerun_cli_reads_the_recording(run) -> None:
    """`rerun rrd print` lists the recorded entities too (the CLI's view of the file)."""
    path, _, _, _ = run
    exe = _rerun_exe()
    proc = subprocess.run(
        [exe, "rrd", "print", "-v", str(path)], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "/world/camera/image" in proc.stdout


def test_every_descriptor_names_a_unit_per_feature():
    from qp_servo.targets import target_kind, target_kinds

    examples = {"sphere": (0.05,), "marker": (0.1, "DICT_4X4_50", 0)}
    units = {}
    for kind in target_kinds():
        cls = target_kind(kind)
        target = cls(*examples[kind])
        for name in cls.descriptor_names:
            d = target.descriptor(name)
            assert len(d.feature_units) == d.size
            units.update(zip(d.feature_names, d.feature_units, strict=True))
    assert [units[f] for f in ("c.u", "p90.v", "s.x", "t.z", "tu.y", "log_z")] == [
        "px",
        "px",
        "sphere radii",
        "m",
        "rad",
        "1",
    ]


def test_a_merged_marker_comparison_is_framed_on_its_camera_and_target(tmp_path):
    """The merge frames the 3-D views on the first run's camera and target; a marker is
    recorded as a box, not an ellipsoid, and must be found too (it fell back to the
    default frame)."""
    from qp_servo.recording.merge import _first_frame, _recorded_prefixes
    from qp_servo.runs.episode import ControllerSpec, run_recorded
    from qp_servo.scenario import load_scenario

    scenario = load_scenario("marker_textbook").with_overrides(
        duration_s=0.1, kinematic=True, width=160, height=120
    )
    part = str(tmp_path / "part.rrd")
    run_recorded(ControllerSpec("ibvs-points"), scenario, part, 1, prefix="ibvs-points")
    reader = RrdReader(part)
    frame = _first_frame([reader], list(_recorded_prefixes(reader)))
    assert frame is not None
    camera, target = np.array(frame[0]), np.array(frame[1])
    assert 0.3 < np.linalg.norm(target - camera) < 2.0  # The marker ahead of the camera.
