"""Issue 21's "Done when", on the simulated FR3: 20 views through k1 = -0.25, k2 = 0.08,
p1 = 0.001, p2 = -0.0005 at 640 x 480, calibrated, against the MuJoCo camera and the
scene's mount; then ``qp`` on the circle with that calibration. Seed 0, deterministic.

Slow (CI's second step: ``pytest -m slow``). The same figures over 18 seeds:
``python benchmarks/calibration_sim.py --seeds 18`` (docs/calibration.md).
"""

from __future__ import annotations

import numpy as np
import pytest

from qp_servo.acquisition import collect_views, intrinsics_errors, mount_error
from qp_servo.calibration import CalibrationBoard, save_mount
from qp_servo.calibration.folder import folder_hand_eye, folder_intrinsics
from qp_servo.lens import Lens
from qp_servo.runs.episode import ControllerSpec, SceneSpec, run_controller
from qp_servo.scenario import load_scenario
from qp_servo.scene import load_scene

pytestmark = pytest.mark.slow

DISTORTION = (-0.25, 0.08, 0.001, -0.0005)
BOARD = CalibrationBoard()


@pytest.fixture(scope="module")
def calibration(tmp_path_factory):
    """The acquisition, the intrinsics (as a Lens) and the hand-eye result, with both
    files written in the folder."""
    folder = tmp_path_factory.mktemp("fr3")
    acquisition = collect_views(load_scene("fr3_sphere"), 20, folder, DISTORTION, seed=0)
    found = folder_intrinsics(folder, BOARD).result
    K = found.K
    lens = Lens(640, 480, K[0, 0], K[1, 1], K[0, 2] + 0.5, K[1, 2] + 0.5, tuple(found.distortion))
    lens.save(folder / "intrinsics.json", found.rms_px)
    hand_eye = folder_hand_eye(folder, lens.K_opencv, np.array(lens.distortion), lens.size, BOARD)
    save_mount(folder / "mount.json", acquisition.parent, hand_eye.result.flange_T_camera)
    return folder, acquisition, found, lens, hand_eye.result


def test_intrinsics_against_the_mujoco_camera(calibration):
    """Measured (seed 0): fx +0.052 %, fy +0.039 %, cx +0.01 px, cy +0.01 px, RMS
    0.108 px, undistortion 0.105 px. Over 18 seeds the undistortion is 0.130 px
    (median), 0.267 px (worst): 7 of 18 seeds exceed 0.15 px."""
    _, acquisition, found, lens, _ = calibration
    errors = intrinsics_errors(lens, acquisition.lens)
    print(errors, found.rms_px)
    assert abs(errors["fx_error_pct"]) < 0.2 and abs(errors["fy_error_pct"]) < 0.2
    assert abs(errors["cx_error_px"]) < 1.0 and abs(errors["cy_error_px"]) < 1.0
    assert errors["undistortion_error_px"] <= 0.15
    assert found.rms_px <= 0.2


def test_hand_eye_against_the_scenes_mount(calibration):
    """Measured (seed 0): 0.09 mm, 0.018 deg (18 seeds: at most 0.13 mm, 0.038 deg)."""
    _, acquisition, _, _, result = calibration
    translation_mm, angle_deg = mount_error(result.flange_T_camera, acquisition.parent_T_camera)
    print(result.summary())
    assert translation_mm < 1.0 and angle_deg < 0.1


def test_qp_tracks_the_circle_on_the_distorted_camera_with_its_calibration(calibration):
    """The steady centre error (the truth, in the MuJoCo pinhole) with the distorted
    camera and its calibration is within 0.1 px of the ideal camera's.

    Without undistortion it is *not* measurably worse here: the target is held at the
    principal point, where the lens moves nothing to third order (k1 r^3 f: 0.0002 px
    at 5 px from the centre). Measured: ideal 0.4585, calibrated 0.4577,
    not undistorted 0.4587 px. The lens shows in the transient, far from the centre
    (benchmarks/calibration_sim.py: the law's measurement error)."""
    folder = calibration[0]
    base = load_scenario("circle")
    scene = SceneSpec("fr3_sphere")
    runs = {
        "ideal": base,
        "calibrated": base.with_overrides(
            distortion=DISTORTION,
            intrinsics=str(folder / "intrinsics.json"),
            camera_mount=str(folder / "mount.json"),
        ),
        "not undistorted": base.with_overrides(distortion=DISTORTION),
    }
    steady = {
        name: run_controller(ControllerSpec("qp"), scenario, scene=scene).metrics[
            "center_error_px_steady"
        ]
        for name, scenario in runs.items()
    }
    print(steady)
    assert abs(steady["calibrated"] - steady["ideal"]) <= 0.1
    assert abs(steady["not undistorted"] - steady["ideal"]) < 0.05
