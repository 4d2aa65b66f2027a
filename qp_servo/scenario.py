"""Scenarios: everything about a run except the controller, read from TOML files.

A scenario file has one top-level key per :class:`Scenario` field; absent keys take
the field's default and ``name`` defaults to the file's stem::

    description = "The sphere circles in the plane facing the camera."
    q0 = [0.0, 0.7853981633974483, -3.141592653589793, 0.0, 0.7853981633974483, 0.0]
    trajectory = "circle:radius=0.15,period=8,plane=yz"
    duration_s = 20.0
    rate_hz = 50.0

The shipped scenarios live in ``scenes_dir()/"scenarios"/NAME.toml``
(:func:`available_scenarios`); :func:`load_scenario` takes such a name or a path.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .camera import FOVY_RANGE_DEG
from .exceptions import InvalidScenario, InvalidTrajectory, QpServoError, hint
from .scene.files import scenes_dir
from .start_poses import parse_start_pose
from .targets.registry import target_kinds
from .toml_files import read_toml
from .trajectories import Trajectory, parse_trajectory

_FLOAT_FIELDS = ("duration_s", "rate_hz", "pixel_noise_px", "drop_frames")
_INT_FIELDS = ("latency_steps", "seed", "width", "height")
#: Largest eye image side, in pixels.
MAX_IMAGE_SIDE_PX = 4096
#: Longest run, s (an hour: 180 000 control steps at 50 Hz, 3.6 million at 1 kHz); a
#: live run without an end has no duration (``--duration forever``).
MAX_DURATION_S = 3600.0
#: Control (and camera) rates, Hz: a period from 1 s down to 1 ms (a Franka's own
#: control rate).
RATE_RANGE_HZ = (1.0, 1000.0)
#: How the simulated camera sees the target: rendered and detected, or exactly.
VISIONS = ("rendered", "exact")


@dataclass(frozen=True)
class Scenario:
    """The conditions of a run. Validated on construction (:class:`InvalidScenario`).

    Attributes:
        name: Non-empty identifier (the file stem for a loaded scenario).
        description: One or two sentences for humans.
        scene: The scene this scenario is written for (its q0 and target path are that
            robot's), or None: it runs on any scene.
        q0: Start configuration of the controlled joints (rad or m), or None: the
            scene's ``home`` keyframe (else qpos0). Its length is checked against the
            scene when the run starts.
        target: The kind of target the scenario is for (a registered kind:
            ``sphere``, ``marker``): it picks the default scene (the kind's
            ``default_scenes``).
        target_rotation: The target's rotation from its home orientation at the start,
            a rotation vector (rad) in the camera's optical frame at the start pose
            (x right, y down, z forward): ``[0, 0, 3.14159]`` turns a marker upside
            down about the optical axis. Constant over the run.
        trajectory: Spec string of the target's trajectory (see :mod:`qp_servo.trajectories`);
            checked with :func:`~qp_servo.trajectories.parse_trajectory`. Without a centre it
            is placed on the camera's optical axis at the start pose.
        duration_s: Length of the run in s, in (0, :data:`MAX_DURATION_S`].
        rate_hz: Control (and camera) rate in Hz, in :data:`RATE_RANGE_HZ`.
        pixel_noise_px: Standard deviation of the noise added to measured image
            features, in pixels, >= 0.
        latency_steps: Delay of the measurement in control steps, integer >= 0.
        drop_frames: Probability in [0, 1) that a camera frame is lost.
        seed: Non-negative integer seeding the noise, the frame drops and a ``random``
            trajectory whose spec has no ``seed``.
        kinematic: If true, the joints follow the commanded velocities exactly
            (integrated), instead of the simulated velocity servos.
        vision: ``rendered`` (the eye renders each frame and the target's detector finds
            it) or ``exact`` (no renderer: the detection is the exact projection of the
            target's geometry at the camera's pose, :meth:`~qp_servo.targets.base.
            Target.exact_detection`, through the same faults; :data:`VISIONS`).
        width, height: Eye camera image size in pixels, in (0, 4096] (an offscreen
            OpenGL buffer larger than that is not available everywhere).
        fovy_deg: Vertical field of view in degrees, in
            :data:`~qp_servo.camera.FOVY_RANGE_DEG`, or None: the camera's own.
        distortion: The eye camera's lens, OpenCV's ``[k1, k2, p1, p2]`` or
            ``[k1, k2, p1, p2, k3]``, or None: an ideal pinhole. The simulation renders
            through it (:class:`~qp_servo.rendering.distorted.DistortedRenderer`); the
            law sees it only through a calibration (``intrinsics``).
        intrinsics: The law's calibration of the camera, an intrinsics JSON file or
            OpenCV's YAML (:meth:`qp_servo.lens.Lens.load`), or None: the law uses the
            MuJoCo camera's pinhole and detections reach it as detected. With a file,
            every detection is undistorted through it first. A relative path in a
            scenario file is relative to that file.
        camera_mount: The law's belief of where the camera sits, a mount JSON file
            (:func:`qp_servo.calibration.load_mount`: the optical frame in a site or
            body of the arm), or None: the MJCF's camera. The simulation keeps the
            MJCF's camera; the law's own model gets this one.
        start_pose: A distribution of start poses (:mod:`qp_servo.start_poses`:
            ``random:roll=0:180,tilt=0:60,offset=0.5,depth=0.5:2``), or None. The seed
            draws the target's start pose relative to the camera, in place of
            ``target_rotation`` and ``trajectory`` (which must then be left at their
            defaults); the loop keeps only a draw in view with a reachable goal.
    """

    name: str
    description: str = ""
    scene: str | None = None
    q0: tuple[float, ...] | None = None
    target: str = "sphere"
    target_rotation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    trajectory: str = "static"
    duration_s: float = 20.0
    rate_hz: float = 50.0
    pixel_noise_px: float = 0.0
    latency_steps: int = 0
    drop_frames: float = 0.0
    seed: int = 0
    kinematic: bool = False
    vision: str = "rendered"
    width: int = 640
    height: int = 480
    fovy_deg: float | None = None
    distortion: tuple[float, ...] | None = None
    intrinsics: str | None = None
    camera_mount: str | None = None
    start_pose: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise InvalidScenario(f"scenario name must be a non-empty string (got {self.name!r})")
        try:
            self._validate()
        except InvalidScenario as exc:
            raise InvalidScenario(f"scenario {self.name!r}: {exc}") from None

    def _validate(self) -> None:
        set_ = object.__setattr__
        if not isinstance(self.description, str):
            raise InvalidScenario(f"description must be a string (got {self.description!r})")
        if not isinstance(self.trajectory, str):
            raise InvalidScenario(f"trajectory must be a spec string (got {self.trajectory!r})")
        if self.scene is not None and (not isinstance(self.scene, str) or not self.scene):
            raise InvalidScenario(f"scene must be a scene name or path (got {self.scene!r})")
        if self.q0 is not None:
            set_(self, "q0", _as_q0(self.q0))
        if not isinstance(self.target, str) or self.target not in target_kinds():
            raise InvalidScenario(
                f"target must be one of {', '.join(target_kinds())} (got {self.target!r})"
            )
        rot = self.target_rotation
        if isinstance(rot, str | bytes) or not hasattr(rot, "__len__") or len(rot) != 3:
            raise InvalidScenario(f"target_rotation must be 3 numbers in rad (got {rot!r})")
        set_(self, "target_rotation", tuple(_as_float("target_rotation", x) for x in rot))
        if self.fovy_deg is not None:
            set_(self, "fovy_deg", _as_float("fovy_deg", self.fovy_deg))
        if self.distortion is not None:
            set_(self, "distortion", _as_distortion(self.distortion))
        for key in ("intrinsics", "camera_mount"):
            value = getattr(self, key)
            if isinstance(value, Path):
                set_(self, key, str(value))
            elif value is not None and (not isinstance(value, str) or not value.strip()):
                raise InvalidScenario(f"{key} must be a file path (got {value!r})")
        if self.start_pose is not None:
            parse_start_pose(self.start_pose)
            if self.trajectory != "static" or any(self.target_rotation):
                raise InvalidScenario(
                    "start_pose draws the target's rotation and position: leave "
                    "target_rotation and trajectory out"
                )
        for key in _FLOAT_FIELDS:
            set_(self, key, _as_float(key, getattr(self, key)))
        for key in _INT_FIELDS:
            set_(self, key, _as_int(key, getattr(self, key)))
        if not isinstance(self.kinematic, bool | np.bool_):
            raise InvalidScenario(f"kinematic must be true or false (got {self.kinematic!r})")
        set_(self, "kinematic", bool(self.kinematic))
        if self.vision not in VISIONS:
            raise InvalidScenario(
                f"vision must be one of {', '.join(VISIONS)} (got {self.vision!r})"
                + hint(str(self.vision), VISIONS)
            )

        for key in ("duration_s", "rate_hz", "width", "height"):
            if getattr(self, key) <= 0:
                raise InvalidScenario(f"{key} must be > 0 (got {getattr(self, key)!r})")
        check_duration_rate(self.duration_s, self.rate_hz, InvalidScenario)
        for key in ("width", "height"):
            if getattr(self, key) > MAX_IMAGE_SIDE_PX:
                raise InvalidScenario(
                    f"{key} must be at most {MAX_IMAGE_SIDE_PX} px (got {getattr(self, key)})"
                )
        for key in ("pixel_noise_px", "latency_steps", "seed"):
            if getattr(self, key) < 0:
                raise InvalidScenario(f"{key} must be >= 0 (got {getattr(self, key)!r})")
        if not 0.0 <= self.drop_frames < 1.0:
            raise InvalidScenario(f"drop_frames must be in [0, 1) (got {self.drop_frames!r})")
        lo, hi = FOVY_RANGE_DEG
        if self.fovy_deg is not None and not lo <= self.fovy_deg <= hi:
            raise InvalidScenario(f"fovy_deg must be in [{lo:g}, {hi:g}] (got {self.fovy_deg!r})")
        try:
            parse_trajectory(self.trajectory, seed=self.seed)
        except InvalidTrajectory as exc:
            raise InvalidScenario(f"bad trajectory: {exc}") from None

    # ------------------------------------------------------------------ derived

    @property
    def dt(self) -> float:
        """Control period in s, ``1 / rate_hz``."""
        return 1.0 / self.rate_hz

    @property
    def n_steps(self) -> int:
        """Number of control steps, ``round(duration_s * rate_hz)`` (at least 1)."""
        return max(1, round(self.duration_s * self.rate_hz))

    def build_trajectory(self) -> Trajectory:
        """The sphere's trajectory, a ``random`` one seeded with :attr:`seed` by default."""
        return parse_trajectory(self.trajectory, seed=self.seed)

    # ------------------------------------------------------------------ conversion

    def with_overrides(self, **overrides: Any) -> Scenario:
        """A copy with some fields replaced; ``None`` values keep the current field.

        Raises:
            InvalidScenario: Unknown field name or an invalid new value.
        """
        unknown = [k for k in overrides if k not in _FIELD_NAMES]
        if unknown:
            raise InvalidScenario(
                f"unknown scenario field {unknown[0]!r} (valid: {', '.join(_FIELD_NAMES)})"
            )
        changes = {k: v for k, v in overrides.items() if v is not None}
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The fields as JSON-serialisable values (``q0`` as a list);
        ``Scenario.from_dict(s.to_dict()) == s``."""
        out = dataclasses.asdict(self)
        out["q0"] = None if self.q0 is None else list(self.q0)
        out["target_rotation"] = list(self.target_rotation)
        if self.distortion is not None:
            out["distortion"] = list(self.distortion)
        return {k: v for k, v in out.items() if v is not None}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], default_name: str | None = None) -> Scenario:
        """Build a scenario from a mapping of field names (e.g. a parsed TOML file).

        Args:
            data: Field name -> value; absent fields take their defaults.
            default_name: The name if ``data`` has none.

        Raises:
            InvalidScenario: Unknown keys, no name, or invalid values.
        """
        if not isinstance(data, Mapping):
            raise InvalidScenario(f"a scenario must be a table of fields (got {data!r})")
        unknown = [k for k in data if k not in _FIELD_NAMES]
        if unknown:
            raise InvalidScenario(
                f"unknown scenario key {unknown[0]!r} (valid: {', '.join(_FIELD_NAMES)})"
            )
        values = dict(data)
        if "name" not in values:
            if default_name is None:
                raise InvalidScenario("scenario has no name")
            values["name"] = default_name
        return cls(**values)


_FIELD_NAMES: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(Scenario))
#: The fields that name files.
_PATH_FIELDS = ("intrinsics", "camera_mount")


def scenarios_dir() -> Path:
    """The folder of the shipped scenario files, ``scenes_dir()/"scenarios"``."""
    return scenes_dir() / "scenarios"


def available_scenarios() -> list[str]:
    """Names of the shipped scenarios (file stems in :func:`scenarios_dir`), sorted."""
    folder = scenarios_dir()
    return sorted(p.stem for p in folder.glob("*.toml")) if folder.is_dir() else []


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a shipped scenario by name, or a scenario file by path.

    ``name_or_path`` is a path if it is a :class:`~pathlib.Path`, contains ``/`` (or the
    platform's separator) or ends with ``.toml``; otherwise it names
    ``scenarios_dir()/NAME.toml``.

    Raises:
        InvalidScenario: Unknown name (the message lists the available ones), missing,
            unreadable or malformed file, or invalid contents; one line, naming the file.
    """
    text = str(name_or_path)
    if isinstance(name_or_path, Path) or "/" in text or "\\" in text or text.endswith(".toml"):
        path = Path(text)
    else:
        path = scenarios_dir() / f"{text}.toml"
        if not path.is_file():
            names = ", ".join(available_scenarios()) or "none"
            raise InvalidScenario(
                f"unknown scenario {text!r} (available: {names}){hint(text, available_scenarios())}"
            )
    data = read_toml(path, InvalidScenario, "scenario file")
    for key in _PATH_FIELDS:  # Relative to the scenario file.
        value = data.get(key)
        if isinstance(value, str) and value.strip() and not Path(value).is_absolute():
            data[key] = str(path.parent / value)
    try:
        return Scenario.from_dict(data, default_name=path.stem)
    except InvalidScenario as exc:
        raise InvalidScenario(f"{path}: {exc}") from None


# --------------------------------------------------------------------------- helpers


def check_duration_rate(
    duration_s: float | None, rate_hz: float, error: type[QpServoError]
) -> None:
    """Refuse a duration (s, None: no end) over :data:`MAX_DURATION_S` or a rate (Hz)
    outside :data:`RATE_RANGE_HZ`, with ``error`` (one line); for the simulated runs'
    scenarios and the live loop's settings alike.
    """
    if duration_s is not None and duration_s > MAX_DURATION_S:
        raise error(f"duration_s must be at most {MAX_DURATION_S:g} s (got {duration_s:g})")
    lo, hi = RATE_RANGE_HZ
    if not lo <= rate_hz <= hi:
        raise error(f"rate_hz must be in [{lo:g}, {hi:g}] Hz (got {rate_hz:g})")


def _is_number(value: object) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def _as_float(key: str, value: object) -> float:
    if not _is_number(value) or not math.isfinite(value):  # type: ignore[arg-type]
        raise InvalidScenario(f"{key} must be a finite number (got {value!r})")
    return float(value)  # type: ignore[arg-type]


def _as_int(key: str, value: object) -> int:
    if not isinstance(value, numbers.Integral) or isinstance(value, bool | np.bool_):
        raise InvalidScenario(f"{key} must be an integer (got {value!r})")
    return int(value)


def _as_distortion(value: object) -> tuple[float, ...]:
    """OpenCV's 4 or 5 distortion coefficients, as 5 floats (k3 = 0 when 4 are given)."""
    if isinstance(value, str | bytes | Mapping) or not hasattr(value, "__len__"):
        raise InvalidScenario(
            f"distortion must be [k1, k2, p1, p2] or [k1, k2, p1, p2, k3] (got {value!r})"
        )
    items = list(value)  # type: ignore[call-overload]
    if len(items) not in (4, 5):
        raise InvalidScenario(
            f"distortion must be 4 or 5 numbers [k1, k2, p1, p2[, k3]] (got {len(items)})"
        )
    values = tuple(_as_float("distortion", x) for x in items)
    return values + (0.0,) * (5 - len(values))


def _as_q0(value: object) -> tuple[float, ...]:
    if isinstance(value, str | bytes | Mapping) or not hasattr(value, "__len__"):
        raise InvalidScenario(f"q0 must be an array of joint positions (got {value!r})")
    items = list(value)  # type: ignore[call-overload]
    if not items:
        raise InvalidScenario("q0 must hold at least one joint position")
    if not all(_is_number(x) and math.isfinite(x) for x in items):
        raise InvalidScenario(f"q0 must hold finite numbers (got {items!r})")
    return tuple(float(x) for x in items)
