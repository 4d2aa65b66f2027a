"""qp_servo: visual servoing in MuJoCo, for any arm, camera and target.

The paper's laws (pseudo-inverse eq. 5, resolved rates eq. 6) and a QP law (mink +
qpsolvers) drive a camera from what it sees. The public API::

    import qp_servo as qs

    result = qs.run_episode("qp", "circle", "sphere_tracking", duration_s=6)
    print(result.metrics["center_error_px_steady"])

    # The law alone, in your own loop:
    scene = qs.load_scene("sphere_tracking")
    K = qs.CameraIntrinsics.from_model(scene.model, scene.camera, 640, 480)
    law = qs.QPLaw(scene.kinematics(), scene.target.descriptor("sphere"), K, period=0.02)
    command = law.compute(qs.Observation(time_s=t, q=q, qdot=qdot, detection=detection))

    # ... or the loops' own control step around it (examples/own_loop.py):
    step = qs.ControlStep(law, scene.target.detector(), scene.target, my_robot,
                          law_intrinsics=K, truth_intrinsics=K, clock=my_clock)
    record = step(k, qs.Frame(image, time_s, k)).record

Rendering is headless by default: MuJoCo picks its OpenGL backend from ``MUJOCO_GL``
when it is first imported, so we set ``MUJOCO_GL=egl`` here, before importing
mujoco, unless the user has chosen a backend already (if mujoco was imported first,
the renderer switches it: :mod:`qp_servo.rendering.renderer`).
"""

import importlib
import importlib.util
import os

os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.3.0"

#: Each public name and the module it is defined in, imported when the name is first
#: read (PEP 562): ``import qp_servo`` itself costs nothing, and the command line can
#: catch a Ctrl-C during the imports of mujoco, OpenCV and Rerun (:mod:`.command`).
_EXPORTS: dict[str, tuple[str, str]] = {
    "ArmKinematics": (".robots", "ArmKinematics"),
    "ArmLimits": (".robots", "ArmLimits"),
    "ArmPose": (".loop.step", "ArmPose"),
    "available_solvers": (".laws.qp.backends", "available_solvers"),
    "CalibrationError": (".calibration", "CalibrationError"),
    "CameraFaults": (".loop.faults", "CameraFaults"),
    "CameraIntrinsics": (".camera", "CameraIntrinsics"),
    "check_preset_name": (".laws", "check_preset_name"),
    "Command": (".laws", "Command"),
    "compare": (".runs.compare", "compare"),
    "ControllerSpec": (".runs.episode", "ControllerSpec"),
    "ControlStep": (".loop.step", "ControlStep"),
    "DESIRED_DEPTH_M": (".targets", "DESIRED_DEPTH_M"),
    "detect_sphere": (".targets.sphere", "detect_sphere"),
    "Detection": (".targets", "Detection"),
    "Detector": (".targets", "Detector"),
    "DistortedRenderer": (".rendering.distorted", "DistortedRenderer"),
    "DriverError": (".robots.driver", "DriverError"),
    "EyeRenderer": (".rendering.renderer", "EyeRenderer"),
    "FeatureDescriptor": (".targets", "FeatureDescriptor"),
    "FeatureState": (".laws", "FeatureState"),
    "Frame": (".loop.frame", "Frame"),
    "FrameTruth": (".loop.frame", "FrameTruth"),
    "FreeCameraKinematics": (".robots", "FreeCameraKinematics"),
    "GeometryError": (".exceptions", "GeometryError"),
    "InvalidController": (".exceptions", "InvalidController"),
    "InvalidDescriptor": (".exceptions", "InvalidDescriptor"),
    "InvalidImage": (".exceptions", "InvalidImage"),
    "InvalidLawOption": (".laws", "InvalidLawOption"),
    "InvalidScenario": (".exceptions", "InvalidScenario"),
    "InvalidTrajectory": (".exceptions", "InvalidTrajectory"),
    "Kinematics": (".robots", "Kinematics"),
    "Law": (".laws", "Law"),
    "LawFactory": (".laws", "LawFactory"),
    "LAWS": (".laws", "LAWS"),
    "LawSettings": (".laws", "LawSettings"),
    "LawStatus": (".laws", "LawStatus"),
    "Lens": (".lens", "Lens"),
    "load_scenario": (".scenario", "load_scenario"),
    "load_scene": (".scene", "load_scene"),
    "make_factory": (".laws", "make_factory"),
    "make_marker_descriptor": (".targets.marker", "make_marker_descriptor"),
    "make_sphere_descriptor": (".targets.sphere", "make_descriptor"),
    "MarkerDetection": (".targets.marker", "MarkerDetection"),
    "MarkerDetector": (".targets.marker", "MarkerDetector"),
    "MarkerTarget": (".targets", "MarkerTarget"),
    "METRIC_KEYS": (".metrics", "METRIC_KEYS"),
    "MetricsAccumulator": (".metrics", "MetricsAccumulator"),
    "Observation": (".laws", "Observation"),
    "parse_trajectory": (".trajectories", "parse_trajectory"),
    "PinvSettings": (".laws", "PinvSettings"),
    "Preset": (".laws", "Preset"),
    "PRESETS": (".laws", "PRESETS"),
    "PseudoInverseLaw": (".laws", "PseudoInverseLaw"),
    "QPBackend": (".laws.qp.backends", "QPBackend"),
    "QPLaw": (".laws", "QPLaw"),
    "QpServoError": (".exceptions", "QpServoError"),
    "QPSettings": (".laws", "QPSettings"),
    "RecordingError": (".recording", "RecordingError"),
    "register": (".targets", "register"),
    "RenderingError": (".exceptions", "RenderingError"),
    "reset_to_home": (".scene", "reset_to_home"),
    "ResolvedRatesLaw": (".laws", "ResolvedRatesLaw"),
    "ResolvedRatesSettings": (".laws", "ResolvedRatesSettings"),
    "RobotDriver": (".robots.driver", "RobotDriver"),
    "RobotState": (".robots.driver", "RobotState"),
    "run_controller": (".runs.episode", "run_controller"),
    "run_episode": (".runs.episode", "run_episode"),
    "RunInfo": (".records.step_record", "RunInfo"),
    "RunResult": (".loop.simulated_loop", "RunResult"),
    "Scenario": (".scenario", "Scenario"),
    "Scene": (".scene", "Scene"),
    "SceneError": (".exceptions", "SceneError"),
    "SceneSpec": (".runs.episode", "SceneSpec"),
    "SettingSpec": (".laws", "SettingSpec"),
    "SimulatedLoop": (".loop.simulated_loop", "SimulatedLoop"),
    "SphereDetection": (".targets.sphere", "SphereDetection"),
    "SphereDetector": (".targets.sphere", "SphereDetector"),
    "SphereTarget": (".targets", "SphereTarget"),
    "StepRecord": (".records.step_record", "StepRecord"),
    "StepRobot": (".loop.step", "StepRobot"),
    "Target": (".targets", "Target"),
    "target_from_model": (".targets", "target_from_model"),
    "target_kinds": (".targets", "target_kinds"),
    "Trajectory": (".trajectories", "Trajectory"),
    "UndistortingDetector": (".targets.undistortion", "UndistortingDetector"),
    "unregister": (".targets", "unregister"),
}

__all__ = [
    "DESIRED_DEPTH_M",
    "LAWS",
    "METRIC_KEYS",
    "PRESETS",
    "ArmKinematics",
    "ArmLimits",
    "ArmPose",
    "CalibrationError",
    "CameraFaults",
    "CameraIntrinsics",
    "Command",
    "ControlStep",
    "ControllerSpec",
    "Detection",
    "Detector",
    "DistortedRenderer",
    "DriverError",
    "EyeRenderer",
    "FeatureDescriptor",
    "FeatureState",
    "Frame",
    "FrameTruth",
    "FreeCameraKinematics",
    "GeometryError",
    "InvalidController",
    "InvalidDescriptor",
    "InvalidImage",
    "InvalidLawOption",
    "InvalidScenario",
    "InvalidTrajectory",
    "Kinematics",
    "Law",
    "LawFactory",
    "LawSettings",
    "LawStatus",
    "Lens",
    "MarkerDetection",
    "MarkerDetector",
    "MarkerTarget",
    "MetricsAccumulator",
    "Observation",
    "PinvSettings",
    "Preset",
    "PseudoInverseLaw",
    "QPBackend",
    "QPLaw",
    "QpServoError",
    "QPSettings",
    "RecordingError",
    "RenderingError",
    "ResolvedRatesLaw",
    "ResolvedRatesSettings",
    "RobotDriver",
    "RobotState",
    "RunInfo",
    "RunResult",
    "Scenario",
    "Scene",
    "SceneError",
    "SceneSpec",
    "SettingSpec",
    "SimulatedLoop",
    "SphereDetection",
    "SphereDetector",
    "SphereTarget",
    "StepRecord",
    "StepRobot",
    "Target",
    "Trajectory",
    "UndistortingDetector",
    "available_solvers",
    "check_preset_name",
    "compare",
    "detect_sphere",
    "load_scenario",
    "load_scene",
    "make_factory",
    "make_marker_descriptor",
    "make_sphere_descriptor",
    "parse_trajectory",
    "register",
    "reset_to_home",
    "run_controller",
    "run_episode",
    "target_from_model",
    "target_kinds",
    "unregister",
]


def __getattr__(name: str):
    """A public name, imported from its module on first use (then kept here); or a
    subpackage (``qp_servo.targets``), as an eager package would have it."""
    if name not in _EXPORTS:
        if importlib.util.find_spec(f"{__name__}.{name}") is not None:  # A subpackage.
            return importlib.import_module(f".{name}", __name__)
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module, attribute = _EXPORTS[name]
    value = getattr(importlib.import_module(module, __name__), attribute)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
