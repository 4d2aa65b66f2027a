"""Reliability: a target lost and found, the wrist singularity, partial views."""

from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import mujoco
import numpy as np
import pytest

from qp_servo.laws.base import Observation
from qp_servo.laws.presets import make_factory
from qp_servo.rendering.renderer import EyeRenderer
from qp_servo.runs.episode import ControllerSpec, run_controller
from qp_servo.scenario import load_scenario
from qp_servo.scene.contract import load_scene
from qp_servo.targets.sphere.detection import detect_sphere

pytestmark = pytest.mark.slow  # Long: CI runs it after the default suite.

PRESETS = ("paper-a", "paper-b", "paper-c", "qp", "qp-triangle")


def _episode(args):
    """Run a preset on a scenario; return per-step arrays (a picklable worker)."""
    name, scenario = args
    records = []
    result = run_controller(
        ControllerSpec(name),
        load_scenario(scenario),
        observers_factory=lambda loop: [records.append],
    )
    return name, {
        "metrics": result.metrics,
        "lost": np.array([r.solver_status == "lost" for r in records]),
        "qdot_cmd": np.array([r.qdot_cmd for r in records]),
        "q": np.array([r.q for r in records]),
        "center": np.array([r.center_error_px for r in records]),
    }


def _episodes(names, scenario):
    with ProcessPoolExecutor(max_workers=2, mp_context=get_context("spawn")) as pool:
        return dict(pool.map(_episode, [(n, scenario) for n in names]))


@pytest.fixture(scope="module")
def lost_and_found():
    return _episodes(PRESETS, "lost_and_found")


@pytest.fixture(scope="module")
def wrist():
    return _episodes((*PRESETS, "pinv"), "wrist_singularity")


def test_lost_steps_are_counted(lost_and_found):
    for run in lost_and_found.values():
        # The sphere is out of view on [1, 2) s and [3, 4) s: 2 x 50 steps.
        assert run["metrics"]["target_lost_steps"] == 100
        assert run["lost"][50:100].all() and run["lost"][150:200].all()
        assert not run["lost"][:50].any()


def test_commands_stay_bounded_while_lost(lost_and_found):
    limits = load_scene("sphere_tracking").kinematics().limits
    for name, run in lost_and_found.items():
        lost_cmd = run["qdot_cmd"][run["lost"]]
        assert np.all(np.isfinite(lost_cmd))
        assert np.all(np.abs(lost_cmd) <= limits.qdot_max), name
        if name.startswith("paper"):
            assert np.all(lost_cmd == 0.0)  # The paper's laws stop (see README).
    qp = lost_and_found["qp"]
    speeds = np.abs(qp["qdot_cmd"][50:100]).max(axis=1)
    assert np.all(np.diff(speeds) <= 1e-12)  # The QP decelerates monotonically to rest.
    assert speeds[-1] == 0.0


def test_tracking_resumes_after_reacquisition(lost_and_found):
    for name in ("paper-a", "paper-b", "qp", "qp-triangle"):
        center = lost_and_found[name]["center"]
        assert center[149] < center[101] / 3, name  # Converging again within 1 s.
        assert center[-1] < 1.0, name
    c = lost_and_found["paper-c"]["center"]
    assert c[149] <= c[101] + 1.0  # paper-c resumes too, on its slow plateau (README).


def test_no_law_returns_nan_or_inf_through_the_wrist_singularity(wrist):
    for name, run in wrist.items():
        assert np.all(np.isfinite(run["qdot_cmd"])), name


def test_pinv_crosses_the_singularity_with_huge_velocities_and_qp_stays_bounded(wrist):
    pinv, qp = wrist["pinv"], wrist["qp"]
    q5 = pinv["q"][:, 4]
    assert np.count_nonzero(np.diff(np.sign(q5))) >= 1  # q5 goes through 0.
    assert np.abs(pinv["qdot_cmd"]).max() > 50.0  # The plain pseudo-inverse blows up.
    assert pinv["metrics"]["velocity_limit_violations"] > 0
    for name in ("qp", "qp-triangle"):
        m = wrist[name]["metrics"]
        assert m["velocity_limit_violations"] == 0 and m["joint_limit_violations"] == 0
        assert m["solver_failures"] == 0
    assert qp["metrics"]["center_error_px"] < 5.0  # And keeps tracking.


@pytest.mark.parametrize("name", PRESETS)
def test_a_truncated_view_is_treated_as_lost(name):
    """A sphere cut by the image border gives untrustworthy moments and silhouette
    points: every law treats that frame as lost rather than use corrupted features."""
    scene = load_scene("sphere_tracking")
    model, qn = scene.model, scene.home
    data = mujoco.MjData(model)
    data.qpos[:6] = qn
    data.mocap_pos[0] = [1.45630315, -0.15005 - 0.6, 0.62747573]  # Cut by the right border.
    mujoco.mj_forward(model, data)
    with EyeRenderer(model) as renderer:
        detection = detect_sphere(renderer.render(data))
        intrinsics = renderer.intrinsics
    assert detection is not None and detection.truncated
    kinematics = scene.kinematics()
    limits = kinematics.limits
    law = make_factory(name)(kinematics, intrinsics, scene.target, 0.02)
    command = law.compute(Observation(0.0, qn.copy(), np.zeros(6), detection))
    assert command.status == "lost"
    assert np.all(np.isfinite(command.qdot)) and np.all(np.abs(command.qdot) <= limits.qdot_max)
