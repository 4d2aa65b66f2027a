r"""Start poses drawn from a seeded distribution: the scenario form of a start-pose sweep.

A scenario's ``start_pose`` spec (``random:roll=0:180,tilt=0:60,offset=0.5,depth=0.5:2``)
replaces its ``target_rotation`` and ``trajectory``: the run's seed draws where the
target is at the start, relative to the camera, and so how far the camera is from its
goal. All in the optical frame of the start camera :math:`c` (x right, y down,
z forward); the goal camera :math:`c^*` sees the target as the unturned, unshifted
scenario would, centred at the desired depth :math:`Z^*`. Drawn, independently:

- roll :math:`\psi \sim U[\psi_0, \psi_1]` (deg) about the optical axis,
- tilt :math:`\theta \sim U[\theta_0, \theta_1]` (deg) about the image-plane axis
  :math:`a = (\cos\varphi, \sin\varphi, 0)`, :math:`\varphi \sim U[0, 360)`,
- the centre's image offset :math:`(x, y)` (normalised image coordinates) uniform in the
  disc of radius ``offset`` times :math:`c_y/f` (a fraction of the half image height),
- the depth :math:`Z = k Z^*`, :math:`\log k \sim U[\log k_0, \log k_1]` (as many
  draws twice as far as half as far).

The rotation from the goal to the start camera, :math:`{}^{c}R_{c^*} = R_a(\theta)
R_z(\psi)`, is the scenario's ``target_rotation`` (its rotation vector: the target
turned by it in the start camera's frame), the centre :math:`t = Z (x, y, 1)` its
``static`` trajectory's ``shift`` :math:`t - (0, 0, Z^*)`. Then the goal camera is

.. math::

    {}^wR_{c^*} = {}^wR_c\, {}^cR_{c^*}, \qquad
    {}^wp_{c^*} = {}^wp_c + {}^wR_c\, \big(t - {}^cR_{c^*} (0, 0, Z^*)\big).

A draw is kept only if the target is in view at the start with every point at least
``margin`` px inside the image, and the goal camera pose is reachable within the
robot's joint limits (:func:`~qp_servo.robots.inverse_kinematics.reach`): checked when
drawn, not assumed. Otherwise the next draw of the same seeded stream is tried, up to
``max_draws`` (:func:`draw_start_pose`); a run records its draw
(:meth:`StartPose.metadata`) and how many draws it took.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from .exceptions import InvalidScenario

#: The spec's form name.
FORM = "random"
#: Keys of a spec and their defaults.
DEFAULTS = {
    "roll": (0.0, 180.0),
    "tilt": (0.0, 60.0),
    "offset": 0.5,
    "depth": (0.5, 2.0),
    "margin": 20.0,
    "draws": 200,
}


@dataclass(frozen=True)
class StartPoseDistribution:
    """The distribution of a ``start_pose`` spec (module docstring).

    Attributes:
        roll_deg: Range of the roll about the optical axis, deg.
        tilt_deg: Range of the tilt about an image-plane axis, deg.
        offset: Largest image offset of the target's centre, a fraction of the half
            image height, in [0, 1).
        depth: Range of :math:`Z/Z^*`, positive.
        margin_px: How far inside the image the target's points must be at the start.
        max_draws: Draws tried before the scenario is refused.
    """

    roll_deg: tuple[float, float] = DEFAULTS["roll"]
    tilt_deg: tuple[float, float] = DEFAULTS["tilt"]
    offset: float = DEFAULTS["offset"]
    depth: tuple[float, float] = DEFAULTS["depth"]
    margin_px: float = DEFAULTS["margin"]
    max_draws: int = DEFAULTS["draws"]

    def __post_init__(self) -> None:
        for name in ("roll_deg", "tilt_deg", "depth"):
            lo, hi = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise InvalidScenario(f"start_pose {name}: need lo <= hi (got {lo}:{hi})")
        if not (0.0 <= self.roll_deg[0] and self.roll_deg[1] <= 180.0):
            raise InvalidScenario(f"start_pose roll must be within 0:180 deg (got {self.roll_deg})")
        if not (0.0 <= self.tilt_deg[0] and self.tilt_deg[1] < 90.0):
            raise InvalidScenario(f"start_pose tilt must be within 0:90 deg (got {self.tilt_deg})")
        if not self.depth[0] > 0.0:
            raise InvalidScenario(f"start_pose depth must be positive (got {self.depth})")
        if not 0.0 <= self.offset < 1.0:
            raise InvalidScenario(f"start_pose offset must be in [0, 1) (got {self.offset})")
        if not self.margin_px >= 0.0:
            raise InvalidScenario(f"start_pose margin must be >= 0 (got {self.margin_px})")
        if self.max_draws < 1:
            raise InvalidScenario(f"start_pose draws must be >= 1 (got {self.max_draws})")


@dataclass(frozen=True)
class StartPose:
    """One draw: where the target is at the start, seen from the start camera.

    Attributes:
        roll_deg, tilt_deg, tilt_axis_deg: :math:`\\psi, \\theta, \\varphi` (deg).
        x, y: The centre's normalised image coordinates.
        depth_ratio: :math:`k = Z / Z^*`.
    """

    roll_deg: float
    tilt_deg: float
    tilt_axis_deg: float
    x: float
    y: float
    depth_ratio: float

    def rotation(self) -> np.ndarray:
        r""":math:`{}^cR_{c^*} = R_a(\theta) R_z(\psi)` (3, 3)."""
        phi = math.radians(self.tilt_axis_deg)
        axis = np.array([math.cos(phi), math.sin(phi), 0.0])
        tilt = Rotation.from_rotvec(math.radians(self.tilt_deg) * axis)
        roll = Rotation.from_rotvec([0.0, 0.0, math.radians(self.roll_deg)])
        return (tilt * roll).as_matrix()

    def target_rotation(self) -> tuple[float, float, float]:
        """The scenario's ``target_rotation``: the rotation vector of :meth:`rotation`."""
        return tuple(float(v) for v in Rotation.from_matrix(self.rotation()).as_rotvec())

    def centre(self, desired_depth: float) -> np.ndarray:
        """The target's centre :math:`t = Z (x, y, 1)` (3,) m, start optical frame."""
        z = self.depth_ratio * float(desired_depth)
        return z * np.array([self.x, self.y, 1.0])

    def shift(self, desired_depth: float) -> np.ndarray:
        """The ``static`` trajectory's shift :math:`t - (0, 0, Z^*)` (3,) m."""
        return self.centre(desired_depth) - np.array([0.0, 0.0, float(desired_depth)])

    def goal_pose(
        self, camera_rotation: np.ndarray, camera_position: np.ndarray, desired_depth: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The goal camera :math:`({}^wR_{c^*}, {}^wp_{c^*})` for a start camera
        (world-from-optical rotation, optical centre m)."""
        r = self.rotation()
        local = self.centre(desired_depth) - r @ np.array([0.0, 0.0, float(desired_depth)])
        return camera_rotation @ r, camera_position + camera_rotation @ local

    def metadata(self) -> dict[str, float]:
        """The draw as run metrics (``start_*`` keys)."""
        return {
            "start_roll_deg": self.roll_deg,
            "start_tilt_deg": self.tilt_deg,
            "start_tilt_axis_deg": self.tilt_axis_deg,
            "start_x": self.x,
            "start_y": self.y,
            "start_depth_ratio": self.depth_ratio,
        }


def parse_start_pose(spec: str) -> StartPoseDistribution:
    """Read a ``start_pose`` spec: ``random`` then ``:key=value,...`` with keys ``roll``,
    ``tilt`` (``lo:hi`` deg), ``offset`` (fraction of the half image height),
    ``depth`` (``lo:hi``, times :math:`Z^*`), ``margin`` (px), ``draws`` (count).

    Raises:
        InvalidScenario: Another form, an unknown key or a bad value (one line).
    """
    if not isinstance(spec, str):
        raise InvalidScenario(f"start_pose must be a spec string (got {spec!r})")
    form, _, rest = spec.partition(":")
    if form.strip() != FORM:
        raise InvalidScenario(f"start_pose form must be {FORM!r} (got {form!r})")
    values: dict[str, object] = dict(DEFAULTS)
    for item in filter(None, (part.strip() for part in rest.split(","))):
        key, eq, text = item.partition("=")
        key = key.strip()
        if not eq or key not in DEFAULTS:
            raise InvalidScenario(
                f"start_pose: unknown item {item!r} (keys: {', '.join(DEFAULTS)}, as key=value)"
            )
        try:
            if isinstance(DEFAULTS[key], tuple):
                lo, colon, hi = text.partition(":")
                values[key] = (float(lo), float(hi if colon else lo))
            elif key == "draws":
                values[key] = int(text)
            else:
                values[key] = float(text)
        except ValueError:
            raise InvalidScenario(f"start_pose {key}: not a number ({text!r})") from None
    return StartPoseDistribution(
        roll_deg=values["roll"],  # type: ignore[arg-type]
        tilt_deg=values["tilt"],  # type: ignore[arg-type]
        offset=values["offset"],  # type: ignore[arg-type]
        depth=values["depth"],  # type: ignore[arg-type]
        margin_px=values["margin"],  # type: ignore[arg-type]
        max_draws=values["draws"],  # type: ignore[arg-type]
    )


def sample(distribution: StartPoseDistribution, rng: np.random.Generator, half_height: float):
    """One draw from ``rng`` (``half_height``: :math:`c_y / f`, the half image height in
    normalised coordinates)."""
    d = distribution
    roll = rng.uniform(*d.roll_deg)
    tilt = rng.uniform(*d.tilt_deg)
    axis = rng.uniform(0.0, 360.0)
    radius = d.offset * half_height * math.sqrt(rng.uniform())
    angle = rng.uniform(0.0, 2.0 * math.pi)
    k = math.exp(rng.uniform(math.log(d.depth[0]), math.log(d.depth[1])))
    return StartPose(
        float(roll),
        float(tilt),
        float(axis),
        radius * math.cos(angle),
        radius * math.sin(angle),
        float(k),
    )


def draw_start_pose(
    distribution: StartPoseDistribution,
    seed: int,
    half_height: float,
    accept: Callable[[StartPose], bool],
) -> tuple[StartPose, int]:
    """The first draw of the seeded stream that ``accept`` keeps, and the number of
    draws it took (1: the first).

    Args:
        distribution: The distribution.
        seed: Seeds the stream (``numpy.random.default_rng``).
        half_height: :math:`c_y / f` of the camera (normalised image coordinates).
        accept: In view at the start and the goal reachable (the loop's check).

    Raises:
        InvalidScenario: No draw kept in ``distribution.max_draws``.
    """
    rng = np.random.default_rng(seed)
    for count in range(1, distribution.max_draws + 1):
        pose = sample(distribution, rng, half_height)
        if accept(pose):
            return pose, count
    raise InvalidScenario(
        f"start_pose: none of {distribution.max_draws} draws (seed {seed}) is in view with a "
        "reachable goal: narrow the distribution"
    )
