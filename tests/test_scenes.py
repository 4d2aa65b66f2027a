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
    np.testing.assert_allclose(law._accel, np.minimum(20.0, factor * limit))
    loose = make_factory("qp", acceleration_limit=None)(fr3.kinematics(), k, fr3.target, 0.02)
    np.testing.assert_allclose(loose._accel, factor * limit)  # The robot's bound stays.
    panda = load_scene("panda_sphere")
    assert panda.acceleration_bounds is None
