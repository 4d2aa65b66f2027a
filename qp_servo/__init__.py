"""qp_servo: visual servoing in MuJoCo, for any arm and camera.

The paper's laws (pseudo-inverse eq. 5, resolved rates eq. 6) and a QP law (mink +
qpsolvers) drive a camera from what it sees. The public API::

    import qp_servo as qs

    result = qs.run_episode("qp", "circle", "sphere_tracking", duration_s=6)
    print(result.metrics["center_error_px_steady"])

    # The law alone, in your own loop:
    scene = qs.load_scene("sphere_tracking")
    K = qs.CameraIntrinsics.from_model(scene.model, scene.camera, 640, 480)
    law = qs.QPLaw(scene.kinematics(), scene.target.descriptor("sphere", 0.8), K)
    command = law.compute(qs.Observation(time_s=t, q=q, qdot=qdot, detection=detection))

Rendering is headless by default: MuJoCo picks its OpenGL backend from ``MUJOCO_GL``
when it is first imported, so we set ``MUJOCO_GL=egl`` here, before importing
mujoco, unless the user has chosen a backend already (if mujoco was imported first,
the renderer switches it: :mod:`qp_servo.rendering`).
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from .camera import CameraIntrinsics  # noqa: E402
from .exceptions import QpServoError, SceneError  # noqa: E402
from .laws import (
    PRESETS,
    Command,
    Controller,
    FeatureState,
    Observation,
    PseudoInverseLaw,
    QPLaw,
    ResolvedRatesLaw,
    make_factory,
)
from .laws.qp.backends import QPBackend, available_solvers  # noqa: E402
from .laws.status import LawStatus  # noqa: E402
from .loop.closed_loop import ClosedLoop, RunResult  # noqa: E402
from .loop.faults import CameraFaults  # noqa: E402
from .metrics import MetricsAccumulator  # noqa: E402
from .rendering.renderer import EyeRenderer  # noqa: E402
from .robots import ArmKinematics, ArmLimits, FreeCameraKinematics, Kinematics  # noqa: E402
from .runs.compare import compare  # noqa: E402
from .runs.episode import ControllerSpec, SceneSpec, run_controller, run_episode
from .scenario import Scenario, load_scenario  # noqa: E402
from .scene.contract import Scene, load_scene  # noqa: E402
from .targets.marker.descriptors import make_marker_descriptor  # noqa: E402
from .targets.marker.detection import MarkerDetection  # noqa: E402
from .targets.marker.detector import MarkerDetector  # noqa: E402
from .targets.marker.target import MarkerTarget
from .targets.sphere.descriptors import DESCRIPTOR_NAMES, make_descriptor  # noqa: E402
from .targets.sphere.detection import SphereDetection, detect_sphere  # noqa: E402
from .targets.sphere.target import SphereTarget  # noqa: E402

__version__ = "0.2.0"

__all__ = [
    "DESCRIPTOR_NAMES",
    "PRESETS",
    "ArmKinematics",
    "ArmLimits",
    "CameraFaults",
    "CameraIntrinsics",
    "ClosedLoop",
    "Command",
    "Controller",
    "ControllerSpec",
    "EyeRenderer",
    "FeatureState",
    "FreeCameraKinematics",
    "Kinematics",
    "LawStatus",
    "MarkerDetection",
    "MarkerDetector",
    "MarkerTarget",
    "MetricsAccumulator",
    "Observation",
    "PseudoInverseLaw",
    "QPBackend",
    "QPLaw",
    "QpServoError",
    "ResolvedRatesLaw",
    "RunResult",
    "Scenario",
    "Scene",
    "SceneError",
    "SceneSpec",
    "SphereDetection",
    "SphereTarget",
    "available_solvers",
    "compare",
    "detect_sphere",
    "load_scenario",
    "load_scene",
    "make_descriptor",
    "make_factory",
    "make_marker_descriptor",
    "run_controller",
    "run_episode",
]
