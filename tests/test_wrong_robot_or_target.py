"""A scene run with the wrong robot kind, or a controller on the wrong target kind:
one line that says what to give instead, read from the project's own lists."""

import shutil

import pytest

from qp_servo.cli.main import main
from qp_servo.exceptions import InvalidDescriptor, SceneError
from qp_servo.laws.presets import PRESETS, make_factory
from qp_servo.scenario import available_scenarios, load_scenario
from qp_servo.scene import load_scene, scenes_dir
from qp_servo.targets.registry import target_kind


@pytest.mark.parametrize("copied", [False, True])
def test_a_free_camera_scene_run_as_an_arm_names_the_free_camera(tmp_path, copied):
    """free_camera_marker (and a user's copy of a free-camera scene, by path) has no
    joint: the error says its camera is a free camera's and names --robot free-camera."""
    name = "free_camera_marker"
    if copied:
        for file in ("free_camera_marker.xml", "sphere_world.xml", "marker_apriltag36h11_0.png"):
            shutil.copy(scenes_dir() / file, tmp_path / file)
        name = str(tmp_path / "free_camera_marker.xml")
    with pytest.raises(SceneError) as info:
        load_scene(name)
    message = str(info.value)
    assert "no hinge or slide joint to control" in message
    assert "--robot free-camera" in message and "mocap body" in message
    assert load_scene(name, robot="free-camera").robot == "free-camera"


def test_demo_takes_the_robot_kind(capsys):
    """``demo --scene free_camera_marker`` says what to give; with ``--robot
    free-camera`` it renders the marker and prints its features."""
    assert main(["demo", "--scene", "free_camera_marker"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--robot free-camera" in err
    assert main(["demo", "--scene", "free_camera_marker", "--robot", "free-camera"]) == 0
    out = capsys.readouterr().out
    assert "marker:" in out and "2.5d" in out


def _advice_lists(needed: str, present: str) -> tuple[list[str], list[str], list[str]]:
    """The scenes and scenarios of the kind ``needed``, and the presets whose descriptor
    is one of the kind ``present``'s."""
    scenes = list(target_kind(needed).default_scenes.values())
    scenarios = [s for s in available_scenarios() if load_scenario(s).target == needed]
    mine = target_kind(present).descriptor_names
    presets = [p.name for p in PRESETS.values() if p.descriptor in mine]
    return scenes, scenarios, presets


@pytest.mark.parametrize(
    "controller, needed, present", [("qp-marker", "marker", "sphere"), ("qp", "sphere", "marker")]
)
def test_a_controller_on_the_wrong_target_names_scenes_scenarios_and_presets(
    controller, needed, present
):
    """The law factory's error names every built-in scene and scenario of the target its
    descriptor needs, and every preset that fits the scene's target."""
    scene = load_scene(target_kind(present).default_scenes["arm"])
    factory = make_factory(controller)
    with pytest.raises(InvalidDescriptor) as info:
        factory(scene.kinematics(), None, scene.target, 0.02)
    message = str(info.value)
    assert "\n" not in message
    assert f"needs a {needed} target: this scene's is a {present}" in message
    scenes, scenarios, presets = _advice_lists(needed, present)
    assert scenarios and presets
    for name in scenes + scenarios + presets:
        assert name in message, name


def test_run_on_the_wrong_target_is_one_line_with_the_advice(capsys):
    code = main(["run", "--controller", "qp-marker", "--duration", "0.1", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "--scene marker_tracking" in err and "--scenario" in err and "marker_circle" in err


def test_demo_with_another_targets_descriptor_names_its_scenes(capsys):
    assert main(["demo", "--descriptor", "2.5d"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "needs a marker target" in err
    for scene in target_kind("marker").default_scenes.values():
        assert scene in err
