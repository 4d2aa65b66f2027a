r"""ViSP's tutorial-boost-vs through qp_servo's own laws: the iterations to converge with
a constant gain, the adaptive gain and continuous sequencing, against ViSP's published
counts.

The set-up is ViSP's ``tutorial-ibvs-4pts-plotter*.cpp`` (the tutorial-ibvs-4pts case):

- a free camera (``vpSimulatorCamera``: the twist applied exactly on SE(3) over
  :math:`T = 0.04` s, here by mink's ``SE3.exp``; each component saturated at 1 m/s
  and 90 deg/s by scaling the whole twist, as ``vpRobot::saturateVelocities`` does);
- four points, the corners of a 0.2 m square (ViSP's ``(-0.1, -0.1, 0)``,
  ``(0.1, -0.1, 0)``, ``(0.1, 0.1, 0)``, ``(-0.1, 0.1, 0)``: our marker frame's corners,
  in our corner order);
- the desired pose :math:`{}^{c^*}M_o` = (0, 0, 0.75 m, no rotation), the start
  :math:`{}^cM_o` = (0.15, -0.1, 1 m) with :math:`\theta u` = (10, -10, 50) deg;
- the interaction matrix at the current points and depths (``vpServo::CURRENT``);
- stop at the first iteration whose error has :math:`\|e\|^2 < 10^{-4}` in normalised
  image coordinates (pixels over f), counting as ViSP counts (the first iteration is 0).

The law is :class:`~qp_servo.laws.pinv.PseudoInverseLaw` on the marker's ``points``
descriptor (depths from the pose of the four corners, exact here) in exact vision: the
corners are the projection of the square, no rendering. Its settings are ViSP's:
``gain=0.5``; ``adaptive_gain=4,0.4,30``; the same with ``sequencing_mu=4``. ViSP's
published counts (tutorial-boost-vs): 191, 91 and 98 iterations.

Usage (prints the Markdown table of docs/usage.md)::

    python benchmarks/visp_gains.py
    python benchmarks/visp_gains.py --json out.json    # also write the table as JSON
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import mink
import numpy as np
from scipy.spatial.transform import Rotation

from qp_servo.camera import CameraIntrinsics
from qp_servo.laws import Observation
from qp_servo.laws.pinv import PseudoInverseLaw
from qp_servo.laws.settings import PinvSettings
from qp_servo.robots import FreeCameraKinematics
from qp_servo.targets.marker.descriptors import MarkerPointsDescriptor
from qp_servo.targets.marker.detection import MarkerDetection
from qp_servo.targets.marker.geometry import marker_corners

#: ViSP's case (tutorial-ibvs-4pts-plotter*.cpp).
PERIOD_S = 0.04
SQUARE_SIDE_M = 0.2
DESIRED_DEPTH_M = 0.75
START_TRANSLATION_M = (0.15, -0.1, 1.0)
START_THETA_U_DEG = (10.0, -10.0, 50.0)
STOP_SQUARED_ERROR = 1e-4
#: vpSimulatorCamera's velocity bounds: 1 m/s and 90 deg/s per component.
MAX_LINEAR_M_S = 1.0
MAX_ANGULAR_RAD_S = math.radians(90.0)
#: The camera (any: the law's pixels scale out; f only converts the stop criterion).
INTRINSICS = CameraIntrinsics(width=640, height=480, f=800.0, cx=320.0, cy=240.0)
MAX_ITERATIONS = 2000

#: The options compared, as law settings, with ViSP's published iteration counts.
CASES: dict[str, tuple[dict, int]] = {
    "constant gain 0.5": ({"gain": 0.5}, 191),
    "adaptive gain (4, 0.4, 30)": ({"adaptive_gain": (4.0, 0.4, 30.0)}, 91),
    "adaptive gain + continuous sequencing (mu = 4)": (
        {"adaptive_gain": (4.0, 0.4, 30.0), "sequencing_mu": 4.0},
        98,
    ),
}


def saturate(twist: np.ndarray, bounds: np.ndarray) -> tuple[np.ndarray, bool]:
    """``vpRobot::saturateVelocities``: the whole twist scaled down so that no component
    exceeds its bound; and whether it was."""
    ratio = float(np.max(np.abs(twist) / bounds))
    return (twist / ratio, True) if ratio > 1.0 else (twist, False)


def converge(settings: dict) -> dict:
    """One run of ViSP's case with the pseudo-inverse law's ``settings``: iterations to
    converge (ViSP's count), saturated steps, the camera's final pose error."""
    kinematics = FreeCameraKinematics(MAX_LINEAR_M_S, MAX_ANGULAR_RAD_S)
    descriptor = MarkerPointsDescriptor(SQUARE_SIDE_M, DESIRED_DEPTH_M, "points")
    law = PseudoInverseLaw(
        kinematics, descriptor, INTRINSICS, PERIOD_S, PinvSettings().replace(**settings)
    )
    world_T_marker = np.eye(4)  # The camera starts at the world's origin: wMo = cMo.
    world_T_marker[:3, :3] = Rotation.from_rotvec(np.radians(START_THETA_U_DEG)).as_matrix()
    world_T_marker[:3, 3] = START_TRANSLATION_M
    world_T_camera = np.eye(4)
    corners_o = marker_corners(SQUARE_SIDE_M)
    bounds = np.array([MAX_LINEAR_M_S] * 3 + [MAX_ANGULAR_RAD_S] * 3)
    qdot = np.zeros(6)
    saturated = 0
    for iteration in range(MAX_ITERATIONS):
        camera_T_marker = np.linalg.inv(world_T_camera) @ world_T_marker
        corners_c = corners_o @ camera_T_marker[:3, :3].T + camera_T_marker[:3, 3]
        detection = MarkerDetection(0, INTRINSICS.project(corners_c))
        q = np.concatenate(
            [world_T_camera[:3, 3], Rotation.from_matrix(world_T_camera[:3, :3]).as_rotvec()]
        )
        command = law.compute(Observation(iteration * PERIOD_S, q, qdot, detection))
        twist, clipped = saturate(command.qdot, bounds)
        saturated += clipped
        world_T_camera = world_T_camera @ mink.SE3.exp(PERIOD_S * twist).as_matrix()
        qdot = twist
        normalised = command.features.error / INTRINSICS.f
        if float(normalised @ normalised) < STOP_SQUARED_ERROR:
            break
    else:
        iteration = None  # Not converged.
    goal = np.eye(4)
    goal[2, 3] = DESIRED_DEPTH_M
    camera_T_marker = np.linalg.inv(world_T_camera) @ world_T_marker
    offset = np.linalg.inv(goal) @ camera_T_marker
    return {
        "iterations": iteration,
        "saturated_steps": saturated,
        "final_translation_error_mm": 1e3 * float(np.linalg.norm(offset[:3, 3])),
        "final_rotation_error_deg": float(
            np.degrees(Rotation.from_matrix(offset[:3, :3]).magnitude())
        ),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", type=Path, help="also write the results to this JSON file")
    parser.add_argument("--quick", action="store_true", help="the same run (it is quick)")
    args = parser.parse_args()
    rows = []
    print(
        "| option (ViSP's tutorial-ibvs-4pts case, T = 0.04 s) | qp_servo iterations | "
        "ViSP iterations | saturated steps | final pose error mm / deg |"
    )
    print("|---|---:|---:|---:|---:|")
    for name, (settings, visp) in CASES.items():
        result = converge(settings)
        rows.append({"option": name, "settings": settings, "visp_iterations": visp} | result)
        iterations = "did not converge" if result["iterations"] is None else result["iterations"]
        print(
            f"| {name} | {iterations} | {visp} | {result['saturated_steps']} | "
            f"{result['final_translation_error_mm']:.2f} / "
            f"{result['final_rotation_error_deg']:.3f} |"
        )
    if args.json is not None:
        args.json.write_text(json.dumps({"cases": rows}, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
