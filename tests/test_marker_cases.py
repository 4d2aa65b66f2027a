"""Marker targets in the closed loop: the textbook case, the classic failures of IBVS
and PBVS as found here (docs/markers.md), the moving marker on the Puma, bad input."""

import re
from pathlib import Path

import numpy as np
import pytest

from qp_servo.cli.main import main
from qp_servo.laws.presets import make_factory
from qp_servo.loop.simulated_loop import SimulatedLoop
from qp_servo.runs.episode import ControllerSpec, SceneSpec, run_controller
from qp_servo.scenario import load_scenario
from qp_servo.scene.contract import load_scene
from qp_servo.scene.files import scenes_dir

pytestmark = pytest.mark.slow  # Long: CI runs it after the default suite.

FREE = SceneSpec(None, "free-camera")


def _free_run(preset: str, case: str, duration: float | None = None):
    scenario = load_scenario(case).with_overrides(duration_s=duration)
    records = []
    loop = SimulatedLoop(scenario, make_factory(preset), robot="free-camera")
    try:
        result = loop.run(observers=[records.append])
    finally:
        loop.close()
    return loop, records, result.metrics


@pytest.fixture(scope="module")
def textbook():
    return _free_run("ibvs-points", "marker_textbook")


def test_point_ibvs_on_the_textbook_case_is_nearly_exponential(textbook):
    """Free camera, four corners, lambda = 2/s, T = 0.02 s: the error norm falls
    monotonically and within 15 % of ||e0|| (1 - lambda T)^k while above 5 px (with
    four points L L^+ is a projection, not the identity), down to <= 0.1 px."""
    loop, records, m = textbook
    norms = np.array([np.linalg.norm(r.error) for r in records])
    ideal = norms[0] * (1.0 - 2.0 * 0.02) ** np.arange(len(norms))
    above = norms > 5.0
    assert above.sum() > 30
    assert np.all(np.diff(norms[above]) < 0.0)
    np.testing.assert_allclose(norms[above], ideal[above], rtol=0.15)
    assert records[-1].mae_px <= 0.1 and m["target_lost_steps"] == 0


def test_the_textbook_final_pose_is_within_1_mm_and_0_1_degree(textbook):
    """The issue's "done when": the camera ends within 1 mm and 0.1 deg of the goal
    (measured 0.056 mm and 0.018 deg, the exact corners 0.002 px off; before the edge
    model fit of qp_servo/marker_vision.py 2.4 mm and 0.24 deg, because the detected
    corners were biased ~0.1 px on the goal's pixel-aligned sides)."""
    from scipy.spatial.transform import Rotation

    loop, records, _ = textbook
    rot, pos = loop.robot.camera_pose(loop.data)
    r_ct = rot.T @ loop.target_rotation
    p_ct = rot.T @ (loop.data.mocap_pos[loop.target_mocap] - pos)
    translation_mm = 1000 * np.linalg.norm(p_ct - [0.0, 0.0, 0.8])
    rotation_deg = np.degrees(np.linalg.norm(Rotation.from_matrix(r_ct).as_rotvec()))
    print(f"\ntextbook final pose: {translation_mm:.3f} mm, {rotation_deg:.3f} deg")
    assert translation_mm < 1.0 and rotation_deg < 0.1
    assert records[-1].center_error_px < 0.05  # The exact corners.


def test_a_half_turn_makes_point_ibvs_retreat_and_lose_the_marker():
    """Chaumette 1998 (i), as found: point IBVS (and the QP on the corners) back away
    along the optical axis until the marker is lost; PBVS and 2.5-D turn the camera
    and converge."""
    for preset in ("ibvs-points", "qp-points"):
        _, _, m = _free_run(preset, "marker_rotation_180", 4.0)
        assert m["retreat_m"] > 0.5 and m["target_lost_steps"] > 50, preset  # 2 m, 89+ lost.
    for preset in ("pbvs", "2.5d"):
        _, _, m = _free_run(preset, "marker_rotation_180", 4.0)
        assert m["settling_time_s"] is not None and m["target_lost_steps"] == 0, preset
        assert m["retreat_m"] < 0.05, preset


def test_the_qp_on_the_corners_ends_the_puma_half_turn_tilted():
    """Found (docs/markers.md): on the Puma, qp-points keeps the half-turned marker in
    view and brings the corners within 2 px of their goal (measured 1.1 px), but the
    camera stops about 19 degrees of tilt from the goal pose: the corner error hardly
    sees a tilt of a small marker."""
    from scipy.spatial.transform import Rotation

    scenario = load_scenario("marker_rotation_180")
    loop = SimulatedLoop(scenario, make_factory("qp-points"), load_scene("marker_tracking"))
    records: list = []
    with loop:
        loop.run(observers=[records.append])
        rot, _ = loop.robot.camera_pose(loop.data)
        angle = np.degrees(
            np.linalg.norm(Rotation.from_matrix(rot.T @ loop.target_rotation).as_rotvec())
        )
    assert records[-1].center_error_px < 2.0
    assert angle > 10.0  # Measured 18.7.
    assert not any(r.solver_status == "lost" for r in records)


def test_the_tilt_case_converges_for_every_law_here():
    """Chaumette 1998 (ii), as found: with our PBVS (s = (c t_o, theta u), whose
    marker centre moves straight to the image centre) a 50 degree tilt does not make
    PBVS lose the marker; point IBVS, PBVS and 2.5-D converge."""
    for preset in ("ibvs-points", "pbvs", "2.5d"):
        _, _, m = _free_run(preset, "marker_tilt", 4.0)
        assert m["settling_time_s"] is not None and m["target_lost_steps"] == 0, preset


def test_the_qp_on_the_corners_tracks_the_moving_marker_on_the_puma():
    """Puma, dynamic, rendered, the marker on the reference circle: qp-points' steady
    mean corner error (the exact corners' mean distance to the desired ones) <= 0.5 px
    (measured 0.445 over 20 s; the detected corners' per-coordinate MAE 0.30) and no
    violation (10 s here: the second half is steady)."""
    circle = load_scenario("marker_circle").with_overrides(duration_s=10.0)
    m = run_controller(ControllerSpec("qp-points"), circle).metrics
    assert m["scene"] == "marker_tracking"
    assert m["center_error_px_steady"] <= 0.5
    assert m["joint_limit_violations"] == 0 and m["velocity_limit_violations"] == 0


def _marker_scene(tmp_path: Path, **custom) -> str:
    text = (scenes_dir() / "marker_tracking.xml").read_text()
    for key, value in custom.items():
        text = re.sub(rf'(name="{key}" data=")[^"]*(")', rf"\g<1>{value}\g<2>", text)
    for name in ("puma560.xml", "sphere_world.xml", "marker_apriltag36h11_0.png"):
        (tmp_path / name).write_bytes((scenes_dir() / name).read_bytes())
    path = tmp_path / "my_marker.xml"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize(
    "custom, fragment",
    [
        ({"marker_size": "0"}, "marker_size must be positive"),
        ({"marker_size": "-0.1"}, "marker_size must be positive"),
        ({"marker_dictionary": "DICT_NOPE"}, "dictionary"),
        ({"marker_id": "100000"}, "id"),
    ],
)
def test_bad_markers_exit_2_with_one_line(tmp_path, custom, fragment, capsys):
    scene = _marker_scene(tmp_path, **custom)
    argv = ["run", "--controller", "ibvs-points", "--scenario", "marker_textbook"]
    code = main([*argv, "--scene", scene, "--duration", "0.1", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and fragment in err and err.count("\n") == 1, err


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (
            [
                "--controller",
                "ibvs-points",
                "--scenario",
                "marker_textbook",
                "--trajectory",
                "static:shift=1.5;0;0",
            ],
            "the target is out of view at the start",
        ),
        (["--controller", "qp", "--scenario", "marker_circle"], "needs a sphere target"),
        (["--controller", "pbvs", "--scenario", "circle"], "needs a marker target"),
    ],
)
def test_marker_misuse_exits_2_with_one_line(argv, fragment, capsys):
    code = main(["run", *argv, "--duration", "0.1", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and fragment in err and err.count("\n") == 1, err


def test_the_visibility_limit_does_not_bind_on_the_half_turn():
    """Found: the QP's results are the same with and without its visibility limit (the
    marker is lost by retreating too far, not by leaving the image)."""
    scenario = load_scenario("marker_rotation_180").with_overrides(duration_s=3.0)
    runs = [
        run_controller(ControllerSpec("qp-points", options=options), scenario, scene=FREE)
        for options in ((), (("visibility_margin_px", None),))
    ]
    keys = ("center_error_px_steady", "retreat_m", "target_lost_steps", "camera_path_m")
    assert [runs[0].metrics[k] for k in keys] == [runs[1].metrics[k] for k in keys]


def test_pixel_noise_on_a_marker_perturbs_its_corners():
    """--pixel-noise on a marker scenario adds noise to the corners (it used to raise:
    the noise model only knew the sphere's ellipse); the QP still tracks within 1 px."""
    circle = load_scenario("marker_circle").with_overrides(duration_s=4.0, pixel_noise_px=0.5)
    m = run_controller(ControllerSpec("qp-points"), circle).metrics
    assert m["center_error_px_steady"] < 1.0
    assert m["joint_limit_violations"] == 0 and m["velocity_limit_violations"] == 0


def test_corner_noise_has_the_stated_spread():
    from qp_servo.targets.marker.detection import MarkerDetection, with_corner_noise

    clean = MarkerDetection(0, np.array([[100.0, 100.0], [200, 100], [200, 200], [100, 200]]))
    rng = np.random.default_rng(0)
    draws = np.array(
        [with_corner_noise(clean, 0.5, rng).corners - clean.corners for _ in range(2000)]
    )
    assert abs(draws.std() - 0.5) < 0.02 and abs(draws.mean()) < 0.02
    assert with_corner_noise(clean, 0.0, rng) is clean


def test_the_textbook_pbvs_loses_the_marker_that_qp_marker_keeps_in_view():
    """marker_visibility (free camera): the textbook PBVS (s = (c*t_c, theta u)) drives
    the camera on a straight line and the corners leave the image (measured: 397 of 400
    steps lost); qp-marker keeps every detected corner at least its 40 px margin inside
    (measured 108 px: its 2.5-D centre goes straight to the image centre) on every step
    and converges within its bounds."""
    scenario = load_scenario("marker_visibility").with_overrides(duration_s=6.0)
    short = scenario.with_overrides(duration_s=2.0)  # Lost within the first second.
    pbvs = run_controller(ControllerSpec("pbvs-camera"), short, scene=FREE).metrics
    assert pbvs["target_lost_steps"] > 50 and pbvs["settling_time_s"] is None
    qp = run_controller(ControllerSpec("qp-marker"), scenario, scene=FREE).metrics
    assert qp["target_lost_steps"] == 0 and qp["image_margin_px_min"] >= 40.0
    assert qp["settling_time_s"] is not None and qp["center_error_px_steady"] <= 0.5
    assert qp["velocity_limit_violations"] == 0 and qp["joint_limit_violations"] == 0


def test_on_the_textbook_pbvs_features_the_visibility_limit_binds():
    """The same case, qp-marker on the textbook PBVS features (--descriptor pose-camera):
    with a 40 px margin the limit holds the corners at the margin (measured 39.98 px at
    the least: the limit is linearised over a step) and the run converges; without it
    the marker is lost, as with PBVS."""
    scenario = load_scenario("marker_visibility").with_overrides(duration_s=6.0)

    def run(margin, duration_s):
        spec = ControllerSpec("qp-marker", "pose-camera", options={"visibility_margin_px": margin})
        return run_controller(spec, scenario.with_overrides(duration_s=duration_s), scene=FREE)

    held = run(40.0, 6.0).metrics
    assert held["target_lost_steps"] == 0 and held["image_margin_px_min"] >= 39.5
    assert held["settling_time_s"] is not None
    free = run(None, 2.0).metrics  # Lost within the first second.
    assert free["target_lost_steps"] > 50
