"""Scene files: found from the installed package, clear errors when missing or bad."""

import pytest

from qp_servo.exceptions import SceneError
from qp_servo.scene.files import available_scenes, load_model, scenes_dir


def test_shipped_scenes_are_found():
    assert {"puma560", "sphere_tracking"} <= set(available_scenes())
    assert (scenes_dir() / "scenarios" / "circle.toml").is_file()
    model = load_model()
    assert model.nu == 6 and model.body("target").mocapid[0] == 0


def test_missing_scene_file_is_a_named_error(tmp_path):
    with pytest.raises(SceneError, match="scene file not found"):
        load_model(str(tmp_path / "nothere.xml"))


def test_malformed_scene_file_is_one_line(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body></worldbody></mujoco>")
    with pytest.raises(SceneError) as info:
        load_model(str(bad))
    assert "cannot load scene" in str(info.value) and "\n" not in str(info.value)


def test_scene_without_the_eye_camera_names_what_is_missing(tmp_path):
    from qp_servo.scene.contract import load_scene

    bare = tmp_path / "bare.xml"
    bare.write_text("<mujoco><worldbody><geom type='sphere' size='0.1'/></worldbody></mujoco>")
    load_model(str(bare))  # Any MJCF file loads; the scene contract is load_scene's.
    with pytest.raises(SceneError, match="no camera 'eye' in the scene"):
        load_scene(str(bare))


def test_a_scene_declares_its_acceleration_bounds_and_the_qp_keeps_the_tighter():
    """fr3.xml: acceleration_limit x safety_factor; the QP uses min(setting, robot's)."""
    import numpy as np

    from qp_servo.camera import CameraIntrinsics
    from qp_servo.laws import make_factory
    from qp_servo.scene import load_scene

    fr3 = load_scene("fr3_sphere")
    limit = np.array(fr3.model.numeric("acceleration_limit").data)
    factor = float(fr3.model.numeric("safety_factor").data[0])
    np.testing.assert_allclose(fr3.acceleration_bounds, factor * limit)
    k = CameraIntrinsics.from_model(fr3.model, fr3.camera, 640, 480)
    law = make_factory("qp")(fr3.kinematics(), k, fr3.target, 0.02)
    np.testing.assert_allclose(law.parts.accel, np.minimum(20.0, factor * limit))
    loose = make_factory("qp", acceleration_limit=None)(fr3.kinematics(), k, fr3.target, 0.02)
    np.testing.assert_allclose(loose.parts.accel, factor * limit)  # The robot's bound stays.
    panda = load_scene("panda_sphere")
    assert panda.acceleration_bounds is None


def test_a_scene_path_is_a_path_and_a_broken_scene_says_all_of_mujocos_message(tmp_path):
    """'nope.xml' and './nope.xml' are files of the working directory (not
    '.../qp_servo/scenes/nope.xml.xml'); MuJoCo's parse error, element and line number
    come on one line."""
    import os

    import pytest

    from qp_servo.exceptions import SceneError
    from qp_servo.scene import load_scene

    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        for name in ("nope.xml", "./nope.xml"):
            with pytest.raises(SceneError) as info:
                load_scene(name)
            assert str(info.value) == f"scene file not found: {tmp_path / 'nope.xml'}"
        (tmp_path / "broken.xml").write_text("<mujoco>\n<worldbody>\n<body>\n</mujoco>\n")
        with pytest.raises(SceneError) as info:
            load_scene("broken.xml")
    finally:
        os.chdir(cwd)
    message = str(info.value)
    assert "\n" not in message and "XML parse error" in message
    assert "line" in message.lower() and len(message.split("XML parse error", 1)[1]) > 10


def test_a_ball_joint_is_not_a_controlled_joint(tmp_path):
    """np.int32 joint types: 'in (FREE, BALL)' was False for a ball joint, which was then
    taken for a hinge; it is skipped, and --joints naming it says why."""
    import pytest

    from qp_servo.exceptions import SceneError
    from qp_servo.scene import load_scene

    xml = tmp_path / "ball.xml"
    xml.write_text(
        """<mujoco><worldbody>
        <body name="arm"><joint name="swivel" type="ball"/><geom type="sphere" size="0.05"/>
          <body name="link"><joint name="elbow" type="hinge" axis="0 1 0" range="-1 1"/>
            <geom type="box" size="0.05 0.05 0.2"/>
            <camera name="eye" pos="0 0 0.3" xyaxes="0 -1 0 0 0 1"/></body></body>
        <body name="target" mocap="true" pos="0.8 0 0.3">
          <geom type="sphere" size="0.05" rgba="0.85 0.05 0.05 1"/></body>
        </worldbody></mujoco>"""
    )
    scene = load_scene(str(xml))
    assert scene.joints == ("elbow",)
    with pytest.raises(SceneError, match="joint 'swivel' is not a hinge or slide joint"):
        load_scene(str(xml), joints=["swivel", "elbow"])


@pytest.mark.parametrize("name", ["panda_sphere", "marker_tracking"])
def test_a_scene_copied_away_from_its_neighbours_says_they_are_relative(tmp_path, name):
    """A shipped scene names its neighbours (the arm, ``sphere_world.xml``, the marker's
    texture) by relative path: copied alone it cannot load, and the one-line error says
    which file is missing, where MuJoCo looked, and to copy the neighbours too."""
    import shutil

    alone = tmp_path / f"{name}.xml"
    shutil.copy(scenes_dir() / alone.name, alone)
    if name == "marker_tracking":  # The includes are there; the texture is not.
        for neighbour in ("puma560.xml", "sphere_world.xml"):
            shutil.copy(scenes_dir() / neighbour, tmp_path / neighbour)
    missing = "panda.xml" if name == "panda_sphere" else "marker_apriltag36h11_0.png"
    with pytest.raises(SceneError) as info:
        load_model(str(alone))
    message = str(info.value)
    assert "\n" not in message
    assert f"'{missing}'" in message and str(tmp_path / missing) in message
    assert "relative" in message and str(scenes_dir()) in message
