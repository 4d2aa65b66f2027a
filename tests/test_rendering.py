"""EyeRenderer: image size and type, intrinsics at custom sizes, buffer handling and
the one-line error when no OpenGL context can be created."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from qp_servo.camera import CameraIntrinsics, optical_pose
from qp_servo.exceptions import RenderingError, SceneError
from qp_servo.rendering.renderer import EyeRenderer
from qp_servo.scene.files import load_model
from qp_servo.targets.sphere.detection import detect_sphere


@pytest.fixture()
def model():
    return load_model("sphere_tracking")


def keyframe_data(model, forward: bool = True) -> mujoco.MjData:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("qn").id)
    if forward:
        mujoco.mj_forward(model, data)
    else:
        mujoco.mj_kinematics(model, data)
    return data


def test_default_image_is_640x480_rgb_uint8(model):
    data = keyframe_data(model)
    with EyeRenderer(model) as eye:
        image = eye.render(data)
        assert (eye.width, eye.height) == (640, 480)
        assert eye.shape == (480, 640, 3)
        assert eye.intrinsics == CameraIntrinsics.from_model(model)
    assert image.shape == (480, 640, 3)
    assert image.dtype == np.uint8
    # The sphere, 0.8 m ahead at qn, is in the middle of the image and red.
    assert image[240, 320, 0] > 100 and image[240, 320, 1] < 30
    assert eye.closed


def test_custom_size_scales_the_intrinsics(model):
    data = keyframe_data(model)
    with EyeRenderer(model) as full, EyeRenderer(model, width=320, height=240) as half:
        assert half.render(data).shape == (240, 320, 3)
        k, k2 = full.intrinsics, half.intrinsics
        assert (k2.width, k2.height) == (320, 240)
        assert k2.f == pytest.approx(k.f / 2.0)
        assert (k2.cx, k2.cy) == (160.0, 120.0)
        big = detect_sphere(full.render(data))
        small = detect_sphere(half.render(data))
    np.testing.assert_allclose(small.center, big.center / 2.0, atol=0.1)
    assert small.radius == pytest.approx(big.radius / 2.0, abs=0.15)


def test_the_buffer_is_the_image_size_and_the_model_is_left_alone(model):
    model.vis.global_.offwidth, model.vis.global_.offheight = 640, 480
    with EyeRenderer(model, width=800, height=600) as eye:  # Larger than the model's.
        assert eye.render(keyframe_data(model)).shape == (600, 800, 3)
    assert (model.vis.global_.offwidth, model.vis.global_.offheight) == (640, 480)


def test_a_fitted_buffer_renders_the_same_image(model):
    """The image of a buffer of the image's size equals mujoco.Renderer's in the
    scene's larger buffer (1280x960), bit for bit."""
    data = keyframe_data(model)
    model.vis.global_.offwidth, model.vis.global_.offheight = 1280, 960
    plain = mujoco.Renderer(model, height=480, width=640)
    try:
        plain.update_scene(data, camera="eye")
        reference = plain.render()
    finally:
        plain.close()
    with EyeRenderer(model, width=640, height=480, cull=False) as eye:
        np.testing.assert_array_equal(eye.render(data), reference)


def test_render_returns_new_arrays_or_fills_out(model):
    data = keyframe_data(model)
    with EyeRenderer(model, width=320, height=240) as eye:
        first, second = eye.render(data), eye.render(data)
        assert first is not second
        np.testing.assert_array_equal(first, second)
        out = np.zeros(eye.shape, dtype=np.uint8)
        assert eye.render(data, out=out) is out
        np.testing.assert_array_equal(out, first)
        with pytest.raises(ValueError):
            eye.render(data, out=np.zeros((10, 10, 3), dtype=np.uint8))


def test_render_after_kinematics_only_uses_the_right_camera_pose(model):
    with EyeRenderer(model, width=320, height=240) as eye:
        forward = eye.render(keyframe_data(model, forward=True))
        kinematics = eye.render(keyframe_data(model, forward=False))
    np.testing.assert_array_equal(kinematics, forward)


def test_moving_the_sphere_moves_the_detection(model):
    data = keyframe_data(model)
    rotation, position = optical_pose(model, data)
    with EyeRenderer(model) as eye:
        k = eye.intrinsics
        data.mocap_pos[0] = rotation @ np.array([0.1, 0.05, 1.0]) + position
        mujoco.mj_forward(model, data)
        det = detect_sphere(eye.render(data))
    expected = k.project(np.array([0.1, 0.05, 1.0]))
    assert np.linalg.norm(det.center - expected) < 1.0  # (Ellipse centre != projection.)


def test_close_is_idempotent_and_final(model):
    eye = EyeRenderer(model, width=64, height=48)
    eye.close()
    eye.close()
    with pytest.raises(RuntimeError):
        eye.render(keyframe_data(model))
    assert "closed" in repr(eye)


def test_unknown_camera_is_a_scene_error(model):
    with pytest.raises(SceneError):
        EyeRenderer(model, camera="nope")


@pytest.mark.parametrize("gl", ["egl", None])
def test_context_failure_is_one_line_rendering_error(model, monkeypatch, gl):
    def fail(*args, **kwargs):
        raise mujoco.FatalError("gladLoadGL error\nsecond line")

    if gl is None:
        monkeypatch.delenv("MUJOCO_GL", raising=False)
    else:
        monkeypatch.setenv("MUJOCO_GL", gl)
    with pytest.raises(RenderingError) as info:
        EyeRenderer(model, make_renderer=fail)
    message = str(info.value)
    assert "\n" not in message
    assert ("MUJOCO_GL='egl'" if gl else "MUJOCO_GL=unset") in message
    assert "MUJOCO_GL=egl" in message and "MUJOCO_GL=osmesa" in message
    assert "gladLoadGL error" in message
