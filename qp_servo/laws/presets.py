"""Named controller presets: a law, a descriptor and documented gains.

A preset names a law class, a descriptor and its typed settings
(:mod:`qp_servo.laws.settings`), written as the changes to that law's defaults: a law
built from its class (``QPLaw(...)``) has the ``qp`` preset's gain and weights,
``PseudoInverseLaw(...)`` paper-a/b's gain, and so on (one source of defaults).
``--gain`` and ``--law-option`` change a preset's settings. How the defaults were
chosen:

- ``paper-a``, ``paper-b`` (eq. 5): lambda = 2 /s. The paper does not state its gain.
  With lambda = 2 a static 60 px error falls to 1/e in 0.5 s; the 50 Hz loop with one
  frame of delay and the 10 ms servos is far from its stability limit (lambda T << 1).
- ``paper-c`` (eq. 6, design reading): k_rr = 0.004 (m/s or rad/s) per px of MAE,
  capped at 0.5: near the desired pose this matches the twist magnitude eq. 5 would
  command with lambda ~ 2 (a lateral image error of 1 px at Z = 0.8 m, f = 416 px,
  needs 1.9 mm of camera motion; lambda * 1.9e-3 ~ 0.004).
- ``qp``: lambda = 4 /s with the target feed-forward from the world-frame target
  estimator (a constant-acceleration Kalman filter of the sphere's centre in the world
  frame with an innovation gate for jumps, ``qp/estimators/world_filter.py``), smoothness 400,
  damping 60 and the depth coordinate weighted 8x its pixel scale: the point chosen
  from the Pareto front of ``benchmarks/specs/qp_pareto.toml`` (docs/qp.md). On the
  reference circle with 0.5 px of noise over 10 seeds it keeps ``qp-image``'s centre
  error (0.50 px) with 3.0 mm of depth error instead of 6.9 and a third of its jitter
  (0.37 against 1.05 rad/s^2); the gate keeps a 0.5 m jump from winding the filter's
  velocity up (joint travel 1.85 rad; 6.7 without the gate, 2.33 for ``qp-image``).
  Its null-space velocity decays with tau ~ T rho / mu ~ 0.9 s (0.2 s for
  ``qp-image``); the jump sweep (docs/qp.md) shows it travels no further for that.
- ``qp-image``: the image-space feed-forward filter
  (``qp/estimators/image_filter.py``), smoothness 200, depth weight 4. Chosen from sweeps on the
  reference circle with and without 0.5 px noise and on a 0.5 m jump (docs/qp.md):
  the damping must stay within a few times the smoothness or null-space velocity
  outlives every transient and the arm drifts; with plain pixel weights the depth
  (1.6 px per unit of s_z against 26 for s_x) lags by 1-2 cm; weighting it 4x brings
  that under 1 cm. The image filter lags the arm's own motion as well as the target's.
- ``qp-triangle``: the paper's triangle descriptor with the same gain as paper-a/b
  (2 /s), ``qp-image``'s smoothness (200), no feed-forward: it isolates what the
  optimisation (limits, smoothness) does from what the descriptor and feed-forward do.
- ``qp-points``: the QP on a marker's four corners (no 3-D point: the image filter),
  ``qp-image``'s smoothness (200) and depth weight (4, for ``--descriptor
  pose|2.5d``), lambda = 8 /s: what is left of the lag behind a moving marker falls as
  1/lambda. On the Puma's ``marker_circle`` the exact corners' mean error is 0.65 px
  at lambda = 4, 0.52 at 6 and 0.45 at 8, with 0.17, 0.27 and 0.47 rad/s^2 of jitter;
  ``marker_textbook`` settles in 2.4 s instead of 4.3 (free camera 2.2 instead of
  3.2).
- ``qp-marker``: the QP on 2.5-D features with the corners kept 40 px in view,
  weights in image motion (``feature_weights`` and ``regularisation`` = twist), task
  scaling, and ``joint_guidance`` = 100 px per rad: on the Puma's start-pose sweep
  every failure without it ended with a joint (4, once 5) pinned at its limit margin
  (179 of 200 succeeded); guided towards the goal's joints it reaches the goal from
  more of them (docs/markers.md, docs/qp.md). The margin is 40 px, not 20: the
  detector lost the marker seen obliquely with a corner 22 px from the border, and the
  guided path takes the corners to the margin more often than the feature path. A
  free camera has no joint limits: the guidance is off there.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from ..camera import CameraIntrinsics
from ..exceptions import InvalidController, InvalidDescriptor, QpServoError, hint
from ..robots import Kinematics
from ..scenario import available_scenarios, load_scenario
from ..scene.contract import ROBOT_KINDS
from ..targets.base import DESIRED_DEPTH_M, Target
from ..targets.registry import check_descriptor_name, target_kind, target_kinds
from .base import Law
from .pinv import PseudoInverseLaw
from .qp.backends import QPBackend
from .qp.law import QPLaw
from .resolved_rates import ResolvedRatesLaw
from .settings import LawSettings

#: Builds a law for a robot, camera, target (:mod:`qp_servo.targets`) and period (s).
LawFactory = Callable[[Kinematics, CameraIntrinsics, Target, float], Law]

#: The laws by name, each with its settings class (``LAWS[name].SETTINGS``).
LAWS: dict[str, type[Law]] = {
    "pinv": PseudoInverseLaw,
    "resolved_rates": ResolvedRatesLaw,
    "qp": QPLaw,
}


@dataclass(frozen=True)
class Preset:
    """A controller preset: a law, a descriptor and the law's settings.

    Attributes:
        name: The preset's name (``--controller``).
        law: A key of :data:`LAWS`.
        descriptor: The default descriptor's name (``--descriptor`` overrides it).
        description: One line.
        changes: The settings in which it differs from the law's defaults.
    """

    name: str
    law: str
    descriptor: str
    description: str
    changes: Mapping[str, Any] = field(default_factory=dict)

    @property
    def settings(self) -> LawSettings:
        """The preset's settings (validated)."""
        return LAWS[self.law].SETTINGS().replace(self.name, **self.changes)

    def with_changes(self, gain: float | None = None, **options: Any) -> LawSettings:
        """The preset's settings with ``gain`` (None: the preset's) and options changed.

        Raises:
            InvalidLawOption: An option the law does not have, or a bad value.
        """
        changes = dict(self.changes) | dict(options)
        if gain is not None:
            changes["gain"] = gain
        return LAWS[self.law].SETTINGS().replace(self.name, **changes)


PRESETS: dict[str, Preset] = {
    p.name: p
    for p in (
        Preset("paper-a", "pinv", "centroid", "paper 3.1: eq. 5, centroid"),
        Preset("paper-b", "pinv", "line", "paper 3.2: eq. 5, centroid + extreme-y points"),
        Preset(
            "paper-c", "resolved_rates", "triangle", "paper 3.3: eq. 6 resolved rates, triangle"
        ),
        Preset(
            "qp",
            "qp",
            "sphere",
            "QP (mink + qpsolvers): exact sphere features, limits, world-frame feed-forward",
        ),
        Preset(
            "qp-image",
            "qp",
            "sphere",
            "QP with the image-space feed-forward filter",
            {"estimator": "image", "smoothness": 200.0, "depth_weight": 4.0},
        ),
        Preset(
            "qp-triangle",
            "qp",
            "triangle",
            "QP with the paper's triangle descriptor, no feed-forward",
            {"gain": 2.0, "feedforward": False, "smoothness": 200.0},
        ),
        Preset("ibvs-points", "pinv", "points", "marker: IBVS on the four corners (eq. 5)"),
        Preset("pbvs", "pinv", "pose", "marker: PBVS on (t, theta u) from solvePnP"),
        Preset(
            "pbvs-camera",
            "pinv",
            "pose-camera",
            "marker: the textbook PBVS on (c*t_c, theta u): a straight camera path",
        ),
        Preset("2.5d", "pinv", "2.5d", "marker: 2.5-D (Malis 1999): centre, log Z, theta u"),
        Preset("ibvs-lines", "pinv", "lines", "marker: IBVS on the four sides' (rho, theta)"),
        Preset(
            "qp-points",
            "qp",
            "points",
            "marker: the QP on the four corners, with limits",
            {"gain": 8.0, "smoothness": 200.0, "depth_weight": 4.0},
        ),
        Preset(
            "qp-marker",
            "qp",
            "2.5d",
            "marker: the QP on 2.5-D features, corners kept in view, robot-independent weights",
            {
                "gain": 4.0,
                "feature_weights": "twist",
                "regularisation": "twist",
                "task_scaling": True,
                "damping": 0.05,
                "smoothness": 0.1,
                "depth_weight": 1.0,
                "joint_guidance": 100.0,
                "visibility_margin_px": 40.0,
            },
        ),
        Preset("pinv", "pinv", "sphere", "eq. 5 with any descriptor (default sphere)"),
        Preset(
            "resolved_rates",
            "resolved_rates",
            "triangle",
            "eq. 6 with any descriptor (default triangle)",
        ),
    )
}


def check_preset_name(name: str) -> Preset:
    """The preset called ``name``.

    Raises:
        InvalidController: For an unknown name (with the nearest one, and the list).
    """
    if name not in PRESETS:
        raise InvalidController(
            f"unknown controller {name!r} (choose from: {', '.join(PRESETS)}){hint(name, PRESETS)}"
        )
    return PRESETS[name]


def wrong_target(descriptor: str, target: Target, *, runs: bool = True) -> str:
    """Why ``descriptor`` cannot run on ``target`` and what to give instead, in one line:
    the built-in scenes (:attr:`~qp_servo.targets.base.Target.default_scenes`) of the
    kind the descriptor is for and, with ``runs``, its shipped scenarios and the
    presets whose descriptor fits ``target``."""
    present = target.kind
    kinds = [k for k in target_kinds() if descriptor in target_kind(k).descriptor_names]
    needed = kinds[0] if kinds else None
    head = (
        f"descriptor {descriptor} needs a {needed or 'different'} target: this scene's is a "
        f"{present} (its descriptors: {', '.join(target.descriptor_names)})"
    )
    if needed is None:
        return head
    scenes = [
        scene if robot == ROBOT_KINDS[0] else f"{scene} with --robot {robot}"
        for robot, scene in target_kind(needed).default_scenes.items()
    ]
    advice = [f"a {needed} scene (--scene {', or '.join(scenes)})"] if scenes else []
    if runs:
        scenarios = [name for name in available_scenarios() if _scenario_target(name) == needed]
        if scenarios:
            advice.append(f"a {needed} scenario (--scenario {', '.join(scenarios)})")
        fits = [p.name for p in PRESETS.values() if p.descriptor in target.descriptor_names]
        if fits:
            advice.append(f"a controller for a {present} ({', '.join(fits)})")
    return f"{head}; give {' or '.join(advice)}" if advice else head


def _scenario_target(name: str) -> str | None:
    """The target kind of the shipped scenario ``name`` (None if it cannot be read)."""
    try:
        return load_scenario(name).target
    except QpServoError:
        return None


def make_factory(
    name: str,
    descriptor: str | None = None,
    gain: float | None = None,
    desired_depth: float = DESIRED_DEPTH_M,
    backend: QPBackend | None = None,
    **options: Any,
) -> LawFactory:
    """A law factory for a preset, with optional descriptor, gain and settings changes
    (checked now, before any work), and, for a QP preset, a backend object instead of
    its ``solver`` (:class:`~qp_servo.laws.qp.backends.QPBackend`: a benchmark's that
    records every problem, a test's that always fails).

    The factory is called as ``factory(kinematics, intrinsics, target, period)``, with
    ``target`` a :class:`~qp_servo.targets.base.Target` (the descriptor must fit it).

    Raises:
        InvalidController: For an unknown preset, setting or an invalid value.
        InvalidDescriptor: For an unknown descriptor.
    """
    preset = check_preset_name(name)
    descriptor_name = descriptor or preset.descriptor
    check_descriptor_name(descriptor_name)
    settings = preset.with_changes(gain, **options)
    law_cls = LAWS[preset.law]
    extra = {}
    if backend is not None:
        if not issubclass(law_cls, QPLaw):
            raise InvalidController(f"a QP backend applies to QP controllers only, not {name}")
        extra["backend"] = backend

    def factory(kinematics, intrinsics, target, period) -> Law:
        if descriptor_name not in target.descriptor_names:
            raise InvalidDescriptor(wrong_target(descriptor_name, target))
        desc = target.descriptor(descriptor_name, desired_depth)
        return law_cls(kinematics, desc, intrinsics, period, settings, **extra)

    return factory
