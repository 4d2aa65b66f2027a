r"""The target's trajectory: its centre as a function of time, in world coordinates.

Units and frames: positions in metres in the MuJoCo world frame (:math:`+z` up), time
:math:`t` in seconds from the start of a run, velocities in m/s. A spec without
``center`` is placed by the loop for its camera (:meth:`Trajectory.anchored`): the
centre is the point at the desired depth on the optical axis at the start pose,
moved by ``shift`` (x right, y down, z forward, in the optical frame at the start
pose), so the same spec runs on any scene. The plane ``image`` is the camera's image
right and image up at the start pose (on the Puma at ``qn``: world :math:`-y` and
:math:`+z`, the world ``yz`` plane).

A trajectory is chosen with a *spec string*, parsed by :func:`parse_trajectory`::

    spec   := NAME [ ":" param { "," param } ]
    param  := KEY "=" VALUE
    NAME   := static | line | circle | figure8 | random | jump
    VALUE  := float                      (radius, period, amplitude, offset, phase)
            | float ";" float ";" float  (center: x;y;z in metres, world frame;
                                          shift: x;y;z in metres, optical frame)
            | axis | float ";" float ";" float
                                         (dir, axis: x, y, z, -x, -y, -z or a vector,
                                          normalised on use)
            | yz | xy | xz | image        (plane)
            | letters from "xyz"         (axes, e.g. yz or xyz)
            | non-negative integer       (seed)

The comma separates parameters and the semicolon separates the coordinates of a
vector, so ``circle:center=1.4;-0.2;0.6,radius=0.1`` is unambiguous. Names, keys and
word values are case-insensitive; spaces around items are ignored. Examples::

    static
    static:center=1.45630315;-0.25005;0.70747573
    line:dir=z,amplitude=0.1,period=6
    circle:radius=0.15,period=8,plane=yz,phase=90
    figure8:amplitude=0.15,period=10
    random:amplitude=0.1,period=8,axes=xyz,seed=3
    jump:offset=0.15,period=4,axis=-y

Every trajectory has a :attr:`Trajectory.spec` that :func:`parse_trajectory` turns
back into an equal trajectory (parameters at their default are left out of it, except
``seed`` of ``random``), and :meth:`Trajectory.describe` for JSON.
"""

from __future__ import annotations

import math
import numbers
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import MISSING, dataclass, field, fields, replace
from itertools import combinations
from typing import Any, ClassVar

import numpy as np

from .exceptions import InvalidTrajectory, hint

#: The trajectory names :func:`parse_trajectory` knows, in documentation order.
TRAJECTORY_NAMES: tuple[str, ...] = ("static", "line", "circle", "figure8", "random", "jump")

Vec3 = tuple[float, float, float]

_AXES: dict[str, Vec3] = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
_AXES_SUBSETS = frozenset("".join(c) for n in (1, 2, 3) for c in combinations("xyz", n))

#: In-plane unit vectors :math:`(e_1, e_2)` of the planes of ``circle`` and ``figure8``.
#: For ``yz`` they are image right and image up at ``qn`` (world :math:`-y`, :math:`+z`),
#: so an increasing angle turns counter-clockwise as the camera sees it.
PLANE_AXES: dict[str, tuple[Vec3, Vec3]] = {
    "yz": ((0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),
    "xy": ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    "xz": ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
}
#: Plane names: the world planes above, and ``image``: the camera's image right and
#: image up at the start pose (:meth:`Trajectory.anchored`), facing the camera on any
#: scene (on the Puma at ``qn`` it is ``yz``).
PLANES: tuple[str, ...] = (*PLANE_AXES, "image")


class Trajectory(ABC):
    """The centre of the target sphere over time (world frame, metres, seconds).

    Subclasses are frozen dataclasses whose fields are the parameters of the spec;
    they validate them on construction and raise :class:`InvalidTrajectory`.
    """

    #: The spec name of the trajectory kind (one of :data:`TRAJECTORY_NAMES`).
    name: ClassVar[str]
    #: Spec key -> (dataclass field, value kind); see :func:`parse_trajectory`.
    _params: ClassVar[dict[str, tuple[str, str]]]

    @abstractmethod
    def position(self, t: float) -> np.ndarray:
        """Centre of the sphere at time ``t`` (s): world position in m, shape (3,)."""

    @abstractmethod
    def velocity(self, t: float) -> np.ndarray:
        """Time derivative of :meth:`position` at ``t``: m/s in the world frame, shape (3,).

        Analytic; meant for tests and metrics (the controller must not see it).
        """

    def anchored(self, anchor: np.ndarray, rotation: np.ndarray) -> Trajectory:
        """This trajectory placed for a camera: a copy whose centre (if the spec gave
        none) is ``anchor + rotation @ shift`` and whose ``image`` plane is the
        camera's image right and image up.

        Args:
            anchor: The default centre (world, m): the loop gives the point at the
                desired depth on the optical axis at the start pose.
            rotation: World-from-optical rotation of the camera at the start pose.
        """
        rotation = np.asarray(rotation, dtype=float)
        center = self.center
        if center is None:
            point = np.asarray(anchor, dtype=float) + rotation @ np.asarray(self.shift)
            center = tuple(float(c) for c in point)
        placed = replace(self, center=center, shift=(0.0, 0.0, 0.0))
        object.__setattr__(placed, "_image_axes", (rotation[:, 0].copy(), -rotation[:, 1].copy()))
        return placed

    def _center(self) -> np.ndarray:
        if self.center is None:
            raise InvalidTrajectory(
                f"{self.name} has no centre yet: place it with anchored() (the loop does)"
            )
        return np.array(self.center)

    def _plane_axes(self) -> tuple[np.ndarray, np.ndarray]:
        plane = getattr(self, "plane", "yz")
        if plane != "image":
            e1, e2 = PLANE_AXES[plane]
            return np.array(e1), np.array(e2)
        axes = getattr(self, "_image_axes", None)
        if axes is None:
            raise InvalidTrajectory("plane=image needs the camera: place it with anchored()")
        return axes

    def discontinuities(self, t_end: float) -> tuple[float, ...]:
        """Times in :math:`(0, t_{end}]` at which :meth:`position` jumps (s).

        Empty for the smooth trajectories.
        """
        return ()

    @property
    def spec(self) -> str:
        """A spec string that :func:`parse_trajectory` turns into an equal trajectory."""
        items = []
        for key, (attr, kind) in self._params.items():
            value = getattr(self, attr)
            if value is None or (key != "seed" and value == _default(type(self), attr)):
                continue
            items.append(f"{key}={_format(kind, value)}")
        return self.name + (":" + ",".join(items) if items else "")

    def describe(self) -> dict[str, Any]:
        """The parameters as JSON-serialisable values, with ``kind`` and ``spec``.

        Vectors are lists; ``dir``/``axis`` are reported as unit vectors.
        """
        out: dict[str, Any] = {"kind": self.name, "spec": self.spec}
        for key, (attr, kind) in self._params.items():
            value = getattr(self, attr)
            if value is None:
                out[key] = None
            elif kind == "dir":
                out[key] = _unit(value).tolist()
            elif kind == "vec3":
                out[key] = [float(v) for v in value]
            else:
                out[key] = value
        return out


# --------------------------------------------------------------------------- kinds


@dataclass(frozen=True)
class Static(Trajectory):
    """The sphere stays at ``center`` (m, world)."""

    name: ClassVar[str] = "static"
    _params: ClassVar[dict[str, tuple[str, str]]] = {
        "center": ("center", "vec3"),
        "shift": ("shift", "vec3"),
    }

    center: Vec3 | None = None
    shift: Vec3 = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        _coerce_center(self)

    def position(self, t: float) -> np.ndarray:
        return np.array(self.center, dtype=float)

    def velocity(self, t: float) -> np.ndarray:
        return np.zeros(3)


@dataclass(frozen=True)
class Line(Trajectory):
    r"""Back and forth along a line: :math:`p(t) = c + A\,\hat d \sin(2\pi t/T)`.

    Starts at ``center`` moving along :math:`+\hat d`; the peak speed is
    :math:`2\pi A/T`.

    Attributes:
        center: :math:`c`, m, world frame.
        direction: :math:`\hat d` (spec key ``dir``); any non-zero vector, normalised on
            use. Default world :math:`+y` (image left at ``qn``).
        amplitude: :math:`A > 0`, m.
        period: :math:`T > 0`, s.
    """

    name: ClassVar[str] = "line"
    _params: ClassVar[dict[str, tuple[str, str]]] = {
        "center": ("center", "vec3"),
        "shift": ("shift", "vec3"),
        "dir": ("direction", "dir"),
        "amplitude": ("amplitude", "float"),
        "period": ("period", "float"),
    }

    center: Vec3 | None = None
    shift: Vec3 = (0.0, 0.0, 0.0)
    direction: Vec3 = _AXES["y"]
    amplitude: float = 0.15
    period: float = 8.0

    def __post_init__(self) -> None:
        _coerce_center(self)
        _coerce_direction(self, "direction", "dir")
        _check_positive("amplitude", self.amplitude)
        _check_positive("period", self.period)

    def position(self, t: float) -> np.ndarray:
        w = 2.0 * math.pi / self.period
        return self._center() + self.amplitude * math.sin(w * t) * _unit(self.direction)

    def velocity(self, t: float) -> np.ndarray:
        w = 2.0 * math.pi / self.period
        return self.amplitude * w * math.cos(w * t) * _unit(self.direction)


@dataclass(frozen=True)
class Circle(Trajectory):
    r"""A circle at constant speed:
    :math:`p(t) = c + r(\cos\theta\, e_1 + \sin\theta\, e_2)`,
    :math:`\theta = 2\pi t/T + \varphi`.

    :math:`(e_1, e_2)` are :data:`PLANE_AXES` of ``plane``. In the default ``yz`` plane
    (facing the camera at ``qn``) :math:`e_1` is image right and :math:`e_2` image up,
    so with the default phase 0 the sphere starts ``radius`` to the right of ``center``
    (an initial image error of :math:`f r / Z`, about 78 px at 0.8 m with
    :math:`f` = 415.7 px) and turns counter-clockwise as the camera sees it. Speed
    :math:`2\pi r/T`.

    Attributes:
        center: :math:`c`, m, world frame.
        radius: :math:`r > 0`, m.
        period: :math:`T > 0`, s.
        plane: ``yz`` (default), ``xy`` or ``xz``.
        phase: :math:`\varphi` in degrees at :math:`t = 0`.
    """

    name: ClassVar[str] = "circle"
    _params: ClassVar[dict[str, tuple[str, str]]] = {
        "center": ("center", "vec3"),
        "shift": ("shift", "vec3"),
        "radius": ("radius", "float"),
        "period": ("period", "float"),
        "plane": ("plane", "plane"),
        "phase": ("phase", "float"),
    }

    center: Vec3 | None = None
    shift: Vec3 = (0.0, 0.0, 0.0)
    radius: float = 0.15
    period: float = 8.0
    plane: str = "yz"
    phase: float = 0.0

    def __post_init__(self) -> None:
        _coerce_center(self)
        _check_positive("radius", self.radius)
        _check_positive("period", self.period)
        _check_plane(self.plane)
        _check_finite("phase", self.phase)

    def _angle(self, t: float) -> float:
        return 2.0 * math.pi * t / self.period + math.radians(self.phase)

    def position(self, t: float) -> np.ndarray:
        e1, e2 = self._plane_axes()
        a = self._angle(t)
        return self._center() + self.radius * (math.cos(a) * e1 + math.sin(a) * e2)

    def velocity(self, t: float) -> np.ndarray:
        e1, e2 = self._plane_axes()
        a = self._angle(t)
        w = 2.0 * math.pi / self.period
        return self.radius * w * (-math.sin(a) * e1 + math.cos(a) * e2)


@dataclass(frozen=True)
class Figure8(Trajectory):
    r"""A figure of eight (Lissajous 1:2, Gerono's lemniscate):
    :math:`p(t) = c + A\,(\sin(\omega t)\, e_1 + \tfrac12 \sin(2\omega t)\, e_2)`,
    :math:`\omega = 2\pi/T`.

    :math:`A` is the half-width along :math:`e_1` and :math:`A/2` the half-height along
    :math:`e_2` (:data:`PLANE_AXES`; image right and up for ``yz``). Starts at the
    crossing point ``center``; peak speed :math:`\sqrt2\, A\omega` (at the crossing).

    Attributes:
        center: :math:`c`, m, world frame.
        amplitude: :math:`A > 0`, m.
        period: :math:`T > 0`, s (one full figure).
        plane: ``yz`` (default), ``xy`` or ``xz``.
    """

    name: ClassVar[str] = "figure8"
    _params: ClassVar[dict[str, tuple[str, str]]] = {
        "center": ("center", "vec3"),
        "shift": ("shift", "vec3"),
        "amplitude": ("amplitude", "float"),
        "period": ("period", "float"),
        "plane": ("plane", "plane"),
    }

    center: Vec3 | None = None
    shift: Vec3 = (0.0, 0.0, 0.0)
    amplitude: float = 0.15
    period: float = 10.0
    plane: str = "yz"

    def __post_init__(self) -> None:
        _coerce_center(self)
        _check_positive("amplitude", self.amplitude)
        _check_positive("period", self.period)
        _check_plane(self.plane)

    def position(self, t: float) -> np.ndarray:
        e1, e2 = self._plane_axes()
        w = 2.0 * math.pi / self.period
        offset = math.sin(w * t) * e1 + 0.5 * math.sin(2.0 * w * t) * e2
        return self._center() + self.amplitude * offset

    def velocity(self, t: float) -> np.ndarray:
        e1, e2 = self._plane_axes()
        w = 2.0 * math.pi / self.period
        return self.amplitude * w * (math.cos(w * t) * e1 + math.cos(2.0 * w * t) * e2)


#: Number of sinusoids per axis of a ``random`` trajectory.
RANDOM_TERMS = 3


@dataclass(frozen=True)
class Random(Trajectory):
    r"""A smooth pseudo-random motion, deterministic for its seed.

    On each axis :math:`i` in ``axes`` (world axes; the others stay at the centre)
    :math:`p_i(t) = c_i + A \sum_{k=1}^{K} w_{ik} \sin(2\pi f_{ik} t + \phi_{ik})`
    with :math:`K` = :data:`RANDOM_TERMS`, weights :math:`w_{ik} > 0` summing to 1 over
    :math:`k` (so :math:`|p_i - c_i| \le A` on every axis), frequencies
    :math:`f_{ik} \sim U(0.5, 1.5)/T` and phases :math:`\phi_{ik} \sim U(0, 2\pi)`,
    drawn from ``numpy.random.default_rng(seed)`` for all three axes whatever ``axes``
    is (so the motion along y is the same for ``axes=yz`` and ``axes=xyz``). The
    sphere is in general *not* at the centre at :math:`t = 0`.

    Attributes:
        center: :math:`c`, m, world frame.
        amplitude: :math:`A > 0`, m, the bound of the offset on each axis.
        period: :math:`T > 0`, s, the mean period of the sinusoids.
        axes: The moving world axes, letters of ``xyz`` in that order (default ``yz``,
            the plane facing the camera).
        seed: Non-negative integer.
    """

    name: ClassVar[str] = "random"
    _params: ClassVar[dict[str, tuple[str, str]]] = {
        "center": ("center", "vec3"),
        "shift": ("shift", "vec3"),
        "amplitude": ("amplitude", "float"),
        "period": ("period", "float"),
        "axes": ("axes", "axes"),
        "seed": ("seed", "int"),
    }

    center: Vec3 | None = None
    shift: Vec3 = (0.0, 0.0, 0.0)
    amplitude: float = 0.1
    period: float = 8.0
    axes: str = "yz"
    seed: int = 0
    _weights: np.ndarray = field(init=False, repr=False, compare=False)
    _omegas: np.ndarray = field(init=False, repr=False, compare=False)
    _phases: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        _coerce_center(self)
        _check_positive("amplitude", self.amplitude)
        _check_positive("period", self.period)
        if not isinstance(self.axes, str) or self.axes not in _AXES_SUBSETS:
            raise InvalidTrajectory(
                f"axes must be distinct letters of 'xyz' in that order (got {self.axes!r})"
            )
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InvalidTrajectory(f"seed must be a non-negative integer (got {self.seed!r})")
        rng = np.random.default_rng(self.seed)
        raw = rng.uniform(0.5, 1.0, size=(3, RANDOM_TERMS))
        freqs = rng.uniform(0.5, 1.5, size=(3, RANDOM_TERMS)) / self.period
        phases = rng.uniform(0.0, 2.0 * math.pi, size=(3, RANDOM_TERMS))
        mask = np.array([[a in self.axes] for a in "xyz"], dtype=float)
        object.__setattr__(self, "_weights", mask * raw / raw.sum(axis=1, keepdims=True))
        object.__setattr__(self, "_omegas", 2.0 * math.pi * freqs)
        object.__setattr__(self, "_phases", phases)

    def position(self, t: float) -> np.ndarray:
        s = np.sin(self._omegas * t + self._phases)
        return self._center() + self.amplitude * (self._weights * s).sum(axis=1)

    def velocity(self, t: float) -> np.ndarray:
        c = np.cos(self._omegas * t + self._phases)
        return self.amplitude * (self._weights * self._omegas * c).sum(axis=1)


@dataclass(frozen=True)
class Jump(Trajectory):
    r"""Steps back and forth between two positions:
    :math:`p(t) = c + \delta\,\hat a\,(\lfloor t/T \rfloor \bmod 2)`.

    At ``center`` on :math:`[0, T)`, displaced by ``offset`` along :math:`\hat a` on
    :math:`[T, 2T)`, back on :math:`[2T, 3T)`, and so on (right-continuous): the first
    jump is at :math:`t = T`; before :math:`t = 0` it stays at ``center``.
    :meth:`velocity` is 0 everywhere (the jumps are not differentiable);
    :meth:`discontinuities` lists the jump times.

    Attributes:
        center: :math:`c`, m, world frame.
        offset: :math:`\delta > 0`, m, the size of every jump.
        period: :math:`T > 0`, s, the time between jumps.
        axis: :math:`\hat a`; any non-zero vector, normalised on use. Default world
            :math:`+y` (image left at ``qn``).
    """

    name: ClassVar[str] = "jump"
    _params: ClassVar[dict[str, tuple[str, str]]] = {
        "center": ("center", "vec3"),
        "shift": ("shift", "vec3"),
        "offset": ("offset", "float"),
        "period": ("period", "float"),
        "axis": ("axis", "dir"),
    }

    center: Vec3 | None = None
    shift: Vec3 = (0.0, 0.0, 0.0)
    offset: float = 0.15
    period: float = 4.0
    axis: Vec3 = _AXES["y"]

    def __post_init__(self) -> None:
        _coerce_center(self)
        _check_positive("offset", self.offset)
        _check_positive("period", self.period)
        _coerce_direction(self, "axis", "axis")

    def position(self, t: float) -> np.ndarray:
        displaced = math.floor(max(t, 0.0) / self.period) % 2
        return self._center() + displaced * self.offset * _unit(self.axis)

    def velocity(self, t: float) -> np.ndarray:
        return np.zeros(3)

    def discontinuities(self, t_end: float) -> tuple[float, ...]:
        n = math.floor(t_end / self.period) if t_end > 0 else 0
        return tuple(k * self.period for k in range(1, n + 1))


_KINDS: dict[str, type[Trajectory]] = {
    cls.name: cls for cls in (Static, Line, Circle, Figure8, Random, Jump)
}


# --------------------------------------------------------------------------- parsing


def parse_trajectory(spec: str, seed: int = 0) -> Trajectory:
    """Build a trajectory from a spec string ``NAME[:key=value,...]`` (see module doc).

    Args:
        spec: The spec, e.g. ``"circle:radius=0.1,period=6"``.
        seed: Seed of a ``random`` trajectory whose spec has no ``seed`` key (a
            ``seed`` in the spec wins); ignored by the other kinds.

    Raises:
        InvalidTrajectory: Unknown name or key, a repeated key, a malformed value, or a
            parameter out of range; the one-line message names the problem.
    """
    if not isinstance(spec, str) or not spec.strip():
        raise InvalidTrajectory(f"empty trajectory spec {spec!r}")
    head, sep, body = spec.strip().partition(":")
    name = head.strip().lower()
    cls = _KINDS.get(name)
    if cls is None:
        raise InvalidTrajectory(
            f"unknown trajectory {head.strip()!r} (choose from: {', '.join(TRAJECTORY_NAMES)})"
            + hint(head.strip(), TRAJECTORY_NAMES)
        )

    def fail(problem: str) -> InvalidTrajectory:
        return InvalidTrajectory(f"trajectory spec {spec!r}: {problem}")

    kwargs: dict[str, Any] = {}
    if sep:
        if not body.strip():
            raise fail("nothing after ':' (expected key=value,...)")
        for item in body.split(","):
            key, eq, text = (s.strip() for s in item.partition("="))
            key = key.lower()
            if not eq or not key:
                raise fail(f"expected key=value, got {item.strip()!r}")
            if key not in cls._params:
                raise fail(
                    f"unknown key {key!r} for {name} (valid: {', '.join(cls._params)})"
                    + hint(key, cls._params)
                )
            attr, kind = cls._params[key]
            if attr in kwargs:
                raise fail(f"key {key!r} given twice")
            try:
                kwargs[attr] = _PARSERS[kind](text)
            except ValueError as exc:
                raise fail(f"{key}: {exc}") from None
    if "seed" in cls._params and "seed" not in kwargs:
        kwargs["seed"] = seed
    try:
        return cls(**kwargs)
    except InvalidTrajectory as exc:
        raise fail(str(exc)) from None


# --------------------------------------------------------------------------- helpers


def _default(cls: type, attr: str) -> Any:
    for f in fields(cls):
        if f.name == attr:
            return None if f.default is MISSING else f.default
    raise AttributeError(attr)


def _unit(v: Vec3) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    return a / np.linalg.norm(a)


def _parse_float(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise ValueError(f"not a number: {text!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"not a finite number: {text!r}")
    return x


def _parse_vec3(text: str) -> Vec3:
    parts = text.split(";")
    if len(parts) != 3:
        raise ValueError(f"expected three numbers x;y;z, got {text!r}")
    x, y, z = (_parse_float(p.strip()) for p in parts)
    return (x, y, z)


def _parse_dir(text: str) -> Vec3:
    word = text.lower()
    sign, letter = (-1.0, word[1:]) if word.startswith("-") else (1.0, word.lstrip("+"))
    if letter in _AXES:
        x, y, z = (sign * c + 0.0 for c in _AXES[letter])
        return (x, y, z)
    if ";" not in text:
        raise ValueError(f"expected x, y, z, -x, -y, -z or a vector a;b;c, got {text!r}")
    return _parse_vec3(text)


def _parse_plane(text: str) -> str:
    word = text.lower()
    if word not in PLANES:
        raise ValueError(f"unknown plane {text!r} (choose from: {', '.join(PLANES)})")
    return word


def _parse_axes(text: str) -> str:
    word = text.lower()
    if not word or any(c not in "xyz" for c in word) or len(set(word)) != len(word):
        raise ValueError(f"expected distinct letters of 'xyz', got {text!r}")
    return "".join(c for c in "xyz" if c in word)


def _parse_int(text: str) -> int:
    if not (text.isascii() and text.isdigit()):
        raise ValueError(f"expected a non-negative integer, got {text!r}")
    return int(text)


_PARSERS: dict[str, Callable[[str], Any]] = {
    "float": _parse_float,
    "vec3": _parse_vec3,
    "dir": _parse_dir,
    "plane": _parse_plane,
    "axes": _parse_axes,
    "int": _parse_int,
}


def _fmt_float(x: float) -> str:
    text = repr(float(x))
    return text[:-2] if text.endswith(".0") else text


def _format(kind: str, value: Any) -> str:
    if kind == "float":
        return _fmt_float(value)
    if kind == "dir":
        nonzero = [i for i, c in enumerate(value) if c != 0.0]
        if len(nonzero) == 1 and abs(value[nonzero[0]]) == 1.0:
            return ("-" if value[nonzero[0]] < 0 else "") + "xyz"[nonzero[0]]
        return ";".join(_fmt_float(c) for c in value)
    if kind == "vec3":
        return ";".join(_fmt_float(c) for c in value)
    return str(value)


def _check_finite(key: str, value: object) -> None:
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise InvalidTrajectory(f"{key} must be a finite number (got {value!r})")
    if not math.isfinite(value):
        raise InvalidTrajectory(f"{key} must be a finite number (got {value!r})")


def _check_positive(key: str, value: object) -> None:
    _check_finite(key, value)
    if value <= 0:  # type: ignore[operator]
        raise InvalidTrajectory(f"{key} must be > 0 (got {_fmt_float(value)})")  # type: ignore[arg-type]


def _coerce_vec3(obj: Trajectory, attr: str, key: str) -> Vec3:
    """Check that ``obj.attr`` is three finite numbers and store it as a float tuple."""
    value = getattr(obj, attr)
    if isinstance(value, str | bytes) or np.ndim(value) != 1 or len(value) != 3:
        raise InvalidTrajectory(f"{key} must be three numbers (got {value!r})")
    for c in value:
        _check_finite(key, c)
    x, y, z = (float(c) for c in value)
    object.__setattr__(obj, attr, (x, y, z))
    return (x, y, z)


def _coerce_direction(obj: Trajectory, attr: str, key: str) -> None:
    """Like :func:`_coerce_vec3`, and the vector must have a usable (non-zero) length."""
    value = _coerce_vec3(obj, attr, key)
    norm = float(np.linalg.norm(value))
    if not (norm > 0.0 and math.isfinite(norm)):
        raise InvalidTrajectory(f"{key} must be a non-zero vector (got {_format('vec3', value)})")


def _check_plane(value: object) -> None:
    if value not in PLANES:
        raise InvalidTrajectory(f"plane must be one of {', '.join(PLANES)} (got {value!r})")


def _coerce_center(obj: Trajectory) -> None:
    """``center`` is None (placed later by :meth:`Trajectory.anchored`) or 3 numbers;
    ``shift`` is 3 numbers and only meaningful without a centre."""
    if obj.center is not None:
        _coerce_vec3(obj, "center", "center")
    _coerce_vec3(obj, "shift", "shift")
    if obj.center is not None and any(obj.shift):
        raise InvalidTrajectory("shift applies to the default centre only: give center or shift")
