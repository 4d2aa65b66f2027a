"""Detections no camera could give (corners millions of pixels apart, what 1e7 px of
pixel noise makes of a marker): the pose fit refuses a marker behind the camera, and
the qp-marker law treats what it cannot use as a lost target or a failed solve; it
never raises and its command stays finite and within its bounds."""

import numpy as np
import pytest

from qp_servo.exceptions import GeometryError
from qp_servo.laws.base import Observation
from qp_servo.laws.presets import make_factory
from qp_servo.loop.simulated_loop import SimulatedLoop
from qp_servo.runs.episode import SceneSpec, run_episode
from qp_servo.scenario import load_scenario
from qp_servo.targets.marker.detection import MarkerDetection
from qp_servo.targets.marker.pose import estimate_marker_pose

#: Corners (px) that 1e7 px of noise gave on marker_circle (seeds 0, 2, 4) and
#: marker_visibility (seed 5), on each of which a fresh qp-marker law raised
#: (a singular matrix, an SVD that did not converge, a pose behind the camera).
ABSURD_CORNERS = {
    "circle-0": [
        [15826477.770250054, 7018321.394951371],
        [-15881179.811416036, -1089372.1134232176],
        [-13367258.029526941, 4328207.687941748],
        [-9563615.751241732, 13240296.183218256],
    ],
    "circle-2": [
        [33852.68673993119, 1669981.863581462],
        [8887683.953934109, 16665788.229907675],
        [13284737.024788195, 2335511.3191626705],
        [5629986.745852918, -1670512.0117977432],
    ],
    "circle-4": [
        [949867.233990337, 6281091.651724953],
        [5101877.183431017, 3898577.8650402403],
        [2437950.019791778, 9698217.318098016],
        [7785872.042424543, 9142426.454488203],
    ],
    "visibility-5": [
        [3355739.3490660796, -680281.405401718],
        [-14189309.232469589, 16764946.148503812],
        [-1610139.8425565762, 8444665.113325842],
        [758790.6841817817, 5022398.822353884],
    ],
}
#: The joints (rad) of the steps where circle-0 and circle-2 came (the singular matrix
#: there depends on them to the 1e-7 rad); the others raised at the keyframe home too.
JOINTS = {
    "circle-0": [
        -5.082935031450989e-07,
        0.7853988915490032,
        -3.1415934098820015,
        5.1347093158872606e-08,
        0.7853985876278479,
        -1.2138945189433256e-07,
    ],
    "circle-2": [
        9.346827288488117e-07,
        0.785398328336325,
        -3.1415939213579978,
        -5.356475704128539e-07,
        0.7853977590896892,
        4.825014425650349e-07,
    ],
}


@pytest.fixture(scope="module")
def loop():
    scenario = load_scenario("marker_circle").with_overrides(vision="exact")
    with SimulatedLoop(scenario, make_factory("qp-marker"), SceneSpec().load(scenario)) as loop:
        yield loop


def test_a_pose_fit_behind_the_camera_is_refused(loop):
    """Gauss-Newton's last step took these corners' marker behind the camera (a NaN
    log Z in the 2.5-D features): the fit must say so, not return that pose."""
    corners = np.array(ABSURD_CORNERS["circle-4"])
    try:
        _, translation = estimate_marker_pose(corners, 0.1, loop.law_intrinsics)
    except GeometryError:
        return
    assert translation[2] > 0.0


@pytest.mark.parametrize("name", sorted(ABSURD_CORNERS))
def test_an_absurd_detection_never_breaks_the_law(loop, name):
    law = make_factory("qp-marker")(
        loop.law.kinematics, loop.law_intrinsics, loop.target, loop.period
    )
    q = np.array(JOINTS.get(name, loop.scene.home))
    detection = MarkerDetection(0, np.array(ABSURD_CORNERS[name]))
    command = law.compute(Observation(0.0, q, np.zeros_like(q), detection))
    assert np.all(np.isfinite(command.qdot))
    assert np.all(np.abs(command.qdot) <= law.limits.qdot_max)


def test_the_probe_runs_to_its_end():
    """marker_visibility seed 3 at 1e7 px raised at step 50 (the world filter's
    estimate from earlier absurd frames): the run now ends, every command within its
    bounds."""
    result = run_episode(
        "qp-marker",
        "marker_visibility",
        pixel_noise_px=1e7,
        seed=3,
        vision="exact",
        duration_s=1.2,
    )
    assert result.metrics["nonfinite_commands"] == 0
    assert result.metrics["velocity_limit_violations"] == 0
    assert result.metrics["target_lost_steps"] > 0
