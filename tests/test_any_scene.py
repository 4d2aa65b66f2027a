"""The scene contract on scenes that are not built in, the free camera against the
ideal exponential decay, exact simulated time at any rate, and contract errors."""

import re
from pathlib import Path

import numpy as np
import pytest

from qp_servo.cli.main import main
from qp_servo.laws.presets import make_factory
from qp_servo.loop.simulated_loop import SimulatedLoop, physics_steps
from qp_servo.runs.episode import ControllerSpec, SceneSpec, run_controller
from qp_servo.scenario import load_scenario
from qp_servo.scene.files import scenes_dir

SEVEN_JOINTS = ("a1", "a2", "a3", "a4", "a5", "a6", "a7")


def _seven_joint_scene(tmp_path: Path) -> Path:
    """A 7-joint arm scene written here: the Panda's kinematics with other joint names,
    the world and the target inline (nothing of it is a built-in scene name)."""
    arm = (scenes_dir() / "panda.xml").read_text()
    for i, name in enumerate(SEVEN_JOINTS, 1):
        arm = re.sub(rf'joint="joint{i}"', f'joint="{name}"', arm)
        arm = re.sub(rf'name="joint{i}"', f'name="{name}"', arm)
    (tmp_path / "arm7.xml").write_text(arm)
    (tmp_path / "sphere_world.xml").write_text((scenes_dir() / "sphere_world.xml").read_text())
    scene = (scenes_dir() / "panda_sphere.xml").read_text().replace("panda.xml", "arm7.xml")
    path = tmp_path / "my_arm7.xml"
    path.write_text(scene)
    return path


@pytest.mark.slow
def test_a_seven_joint_arm_from_a_file_tracks_the_circle(tmp_path):
    """qp on the reference circle, dynamic and rendered: <= 1 px steady, no violation,
    and a quiet null space (no drift once the transient is over)."""
    path = _seven_joint_scene(tmp_path)
    scenario = load_scenario("circle").with_overrides(duration_s=10.0)
    result = run_controller(ControllerSpec("qp"), scenario, scene=SceneSpec(str(path)))
    m = result.metrics
    assert m["scene"] == str(path) and m["steps"] == 500
    assert m["center_error_px_steady"] <= 1.0
    assert m["joint_limit_violations"] == 0 and m["velocity_limit_violations"] == 0
    assert m["joint_travel_rad"] < 10.0  # Bounded: the 7th joint does not wander.


@pytest.mark.slow
def test_seven_joint_null_space_is_quiet_after_a_static_target_is_reached(tmp_path):
    path = _seven_joint_scene(tmp_path)
    scenario = load_scenario("static").with_overrides(duration_s=6.0, kinematic=True)
    loop = SimulatedLoop(scenario, make_factory("qp"), SceneSpec(str(path)).load(scenario))
    qs = []
    try:
        result = loop.run(observers=[lambda r: qs.append(r.q)])
    finally:
        loop.close()
    q = np.array(qs)
    assert q.shape[1] == 7
    assert result.metrics["center_error_px_steady"] < 0.5
    drift = np.abs(q[-1] - q[-100]).max()  # Over the last 2 s: measured 1.9e-3 rad.
    assert drift < 5e-3


@pytest.mark.slow
def test_free_camera_pinv_follows_the_discrete_time_ideal():
    """Free camera, pinv (lambda = 2/s, T = 0.02 s) on a still sphere: the exact sphere
    features decay as e_k = e_0 (1 - lambda T)^k within 5 % while above 1 px."""
    scenario = load_scenario("static").with_overrides(duration_s=3.0)
    errors, mae = [], []
    loop = SimulatedLoop(scenario, make_factory("pinv"), robot="free-camera")
    try:
        loop.run(observers=[lambda r: (errors.append(r.error), mae.append(r.mae_px))])
    finally:
        loop.close()
    norms = np.linalg.norm(np.array(errors), axis=1)
    ideal = norms[0] * (1.0 - 2.0 * 0.02) ** np.arange(len(norms))
    above = np.array(mae) > 1.0
    assert above.sum() > 40  # The check covers the transient.
    np.testing.assert_allclose(norms[above], ideal[above], rtol=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("rate", [50.0, 200.0, 30.0])
def test_simulated_time_is_steps_times_period_at_any_rate(rate):
    steps, timestep = physics_steps(1.0 / rate, 0.002)
    assert abs(steps * timestep - 1.0 / rate) < 1e-15
    assert timestep <= 0.002
    scenario = load_scenario("circle").with_overrides(rate_hz=rate, duration_s=0.2)
    loop = SimulatedLoop(scenario, make_factory("paper-a"))
    try:
        loop.run()
    finally:
        loop.close()
    assert loop.data.time == pytest.approx(scenario.n_steps / rate, abs=1e-9)


def _no_actuators(tmp_path: Path) -> Path:
    text = (scenes_dir() / "sphere_tracking.xml").read_text()
    arm = (scenes_dir() / "puma560.xml").read_text()
    arm = re.sub(r"<actuator>.*</actuator>", "", arm, flags=re.S)
    (tmp_path / "puma560.xml").write_text(arm)
    (tmp_path / "sphere_world.xml").write_text((scenes_dir() / "sphere_world.xml").read_text())
    path = tmp_path / "bare_arm.xml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "extra, fragment",
    [
        (["--camera", "nope"], "no camera 'nope' in the scene"),
        (["--target-body", "nope"], "no target body 'nope'"),
        (["--joints", "j1,j9"], "no joint 'j9'"),
        (["--scene", "nowhere"], "unknown scene 'nowhere'"),
        (
            ["--scenario", "joint_limit", "--q0", "0,0.785,-3.14,0,0.785,0"],
            "the target is out of view at the start",
        ),
        (["--scenario", "joint_limit", "--scene", "panda_sphere"], "written for scene"),
    ],
)
def test_contract_violations_exit_2_with_one_line(extra, fragment, capsys):
    code = main(["run", "--controller", "qp", "--duration", "0.1", "--quiet", *extra])
    err = capsys.readouterr().err
    assert code == 2 and fragment in err and err.count("\n") == 1, err


@pytest.mark.slow
def test_a_joint_without_actuator_needs_kinematic_mode(tmp_path, capsys):
    path = str(_no_actuators(tmp_path))
    code = main(["run", "--controller", "qp", "--duration", "0.1", "--quiet", "--scene", path])
    err = capsys.readouterr().err
    assert code == 2 and "joint 'j1' has no velocity actuator" in err and "--kinematic" in err
    ok = ["run", "--controller", "qp", "--duration", "0.1", "--quiet", "--kinematic"]
    assert main([*ok, "--scene", path]) == 0  # Bounds: --velocity-limit's default.


@pytest.mark.slow
@pytest.mark.parametrize("scene", ["sphere_tracking", "panda_sphere", "ur5e_sphere"])
def test_every_built_in_arm_tracks_the_circle_with_qp(scene):
    """qp on the reference circle, dynamic and rendered (10 s: the second half is
    steady): <= 1 px steady centre error and no violation; the paper's laws run too."""
    circle = load_scenario("circle").with_overrides(duration_s=10.0)
    m = run_controller(ControllerSpec("qp"), circle, scene=SceneSpec(scene)).metrics
    assert m["center_error_px_steady"] <= 1.0
    assert m["joint_limit_violations"] == 0 and m["velocity_limit_violations"] == 0
    short = circle.with_overrides(duration_s=1.0)
    for preset in ("paper-a", "paper-b", "paper-c"):
        paper = run_controller(ControllerSpec(preset), short, scene=SceneSpec(scene)).metrics
        assert paper["steps"] == 50 and paper["target_lost_steps"] == 0


@pytest.mark.slow
def test_free_camera_qp_keeps_its_twist_bounds():
    """The QP on the free camera: the twist stays within its bounds (0.1 m/s here, so
    that they bind) and the sphere is centred."""
    scenario = load_scenario("static").with_overrides(duration_s=4.0)
    loop = SimulatedLoop(scenario, make_factory("qp"), robot="free-camera", velocity_limit=0.1)
    twists = []
    try:
        result = loop.run(observers=[lambda r: twists.append(r.qdot_cmd)])
    finally:
        loop.close()
    twists = np.array(twists)
    assert np.abs(twists[:, :3]).max() == pytest.approx(0.1, rel=1e-6)  # It binds...
    assert result.metrics["velocity_limit_violations"] == 0  # ...and holds.
    assert result.metrics["center_error_px_steady"] < 0.5


def test_a_law_built_from_its_class_has_its_presets_defaults():
    from qp_servo import PseudoInverseLaw, QPLaw, ResolvedRatesLaw, load_scene
    from qp_servo.camera import CameraIntrinsics

    scene = load_scene("sphere_tracking")
    kin, k = scene.kinematics(), CameraIntrinsics.from_fovy(640, 480, 60.0)
    for preset, cls, descriptor in (
        ("qp", QPLaw, "sphere"),
        ("paper-a", PseudoInverseLaw, "centroid"),
        ("paper-c", ResolvedRatesLaw, "triangle"),
    ):
        by_class = cls(kin, scene.target.descriptor(descriptor), k, 0.02)
        by_preset = make_factory(preset)(kin, k, scene.target, 0.02)
        assert by_class.gain == by_preset.gain
        assert by_class.settings == by_preset.settings
        if cls is QPLaw:
            np.testing.assert_array_equal(by_class.parts.weights, by_preset.parts.weights)


@pytest.mark.slow
def test_importing_mujoco_first_still_renders_headless():
    """``import mujoco`` before ``import qp_servo`` (sorted imports) makes MuJoCo pick
    GLFW, which has no display here; the renderer switches it to EGL."""
    import os
    import subprocess
    import sys

    code = (
        "import mujoco, numpy as np\n"
        "import qp_servo as qs\n"
        "scene = qs.load_scene('sphere_tracking')\n"
        "data = mujoco.MjData(scene.model)\n"
        "mujoco.mj_resetDataKeyframe(scene.model, data, scene.model.key('home').id)\n"
        "mujoco.mj_forward(scene.model, data)\n"
        "with qs.EyeRenderer(scene.model) as eye:\n"
        "    assert qs.detect_sphere(eye.render(data)) is not None\n"
        "print('rendered')\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120
    )
    assert proc.returncode == 0 and "rendered" in proc.stdout, proc.stderr[-1500:]
    assert "Warning" not in proc.stderr, proc.stderr[-1500:]  # A supported order: silent.


def _puma_with_j2_range(tmp_path: Path, joint: str) -> Path:
    """sphere_tracking with the Puma's j2 declared by ``joint`` (its attributes)."""
    arm = (scenes_dir() / "puma560.xml").read_text()
    arm, count = re.subn(r'<joint name="j2" range="[^"]*"', f'<joint name="j2" {joint}', arm)
    assert count == 1
    (tmp_path / "puma560.xml").write_text(arm)
    (tmp_path / "sphere_world.xml").write_text((scenes_dir() / "sphere_world.xml").read_text())
    path = tmp_path / "odd_range.xml"
    path.write_text((scenes_dir() / "sphere_tracking.xml").read_text())
    return path


@pytest.mark.parametrize(
    "joint, fragment",
    [
        ('range="1 -1"', "inverted"),  # autolimits: MuJoCo takes it as unlimited.
        ('range="0.5 0.5"', "zero width"),  # Likewise.
        ('range="0.5 0.5" limited="true"', "range[0] should be smaller"),  # MuJoCo's own.
    ],
)
def test_an_inverted_or_empty_joint_range_is_refused_naming_the_joint(
    tmp_path, capsys, joint, fragment
):
    """A range MuJoCo ignores (lo > hi, or lo == hi but not its default 0 0) would make
    the joint unlimited without a word: the scene is refused, in one line naming j2."""
    path = str(_puma_with_j2_range(tmp_path, joint))
    code = main(["run", "--controller", "qp", "--duration", "0.1", "--quiet", "--scene", path])
    err = capsys.readouterr().err
    assert code == 2 and fragment in err and "j2" in err and err.count("\n") == 1, err
