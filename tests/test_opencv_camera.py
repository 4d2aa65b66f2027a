"""The OpenCV camera source: a video file played at its frame rate, the newest frame
kept, and a distorted lens undistorted to the pinhole the laws use (the detected
sphere lands where the ideal camera sees it)."""

from __future__ import annotations

import time

import cv2
import mujoco
import numpy as np
import pytest

from qp_servo.calibration import (
    IntrinsicsRecord,
    distort_image,
    load_intrinsics,
    save_intrinsics,
    to_opencv_camera_matrix,
)
from qp_servo.camera import camera_id
from qp_servo.exceptions import CameraError
from qp_servo.live.clock import WallClock
from qp_servo.live.opencv_camera import OpenCVCamera, parse_source
from qp_servo.rendering.renderer import EyeRenderer
from qp_servo.scene import load_scene, reset_to_home
from qp_servo.targets.sphere.detection import detect_sphere

#: A lens like the calibration tests' (qp_servo/calibration/README.md).
DISTORTION = np.array([-0.25, 0.08, 0.001, -0.0005, 0.0])


@pytest.fixture(scope="module")
def renders():
    """Eye images of the Puma's sphere, moved across the image, and the eye's pinhole."""
    scene = load_scene("sphere_tracking")
    model, data = scene.model, mujoco.MjData(scene.model)
    reset_to_home(model, data)
    mocap = int(model.body(scene.target_body).mocapid[0])
    home = data.mocap_pos[mocap].copy()
    cam = camera_id(model, scene.camera)
    right = data.cam_xmat[cam].reshape(3, 3)[:, 0]  # The image's +u in the world.
    images = []
    with EyeRenderer(model) as eye:
        for shift in np.linspace(0.0, 0.25, 6):
            data.mocap_pos[mocap] = home + shift * right
            mujoco.mj_forward(model, data)
            images.append(eye.render(data))
        intrinsics = eye.intrinsics
    return images, intrinsics


def calibration_of(intrinsics, distortion=None) -> IntrinsicsRecord:
    K = to_opencv_camera_matrix(intrinsics.matrix)
    dist = np.zeros(5) if distortion is None else distortion
    return IntrinsicsRecord(K, dist, (intrinsics.width, intrinsics.height))


class FakeCapture:
    """A ``VideoCapture`` seam: a device delivering ``frames`` (BGR) at ``fps``."""

    def __init__(self, frames, fps: float = 100.0) -> None:
        self.frames = frames
        self.period = 1.0 / fps
        self.i = 0

    def isOpened(self) -> bool:  # noqa: N802 - OpenCV's name.
        return True

    def get(self, prop) -> float:
        return 0.0

    def read(self):
        time.sleep(self.period)
        frame = self.frames[min(self.i, len(self.frames) - 1)]
        self.i += 1
        return True, frame.copy()

    def release(self) -> None:
        pass


def test_sources_parse_as_devices_files_or_urls(tmp_path):
    assert parse_source("0") == 0 and parse_source(" 2 ") == 2
    assert parse_source("rtsp://camera/stream") == "rtsp://camera/stream"
    video = tmp_path / "v.avi"
    video.write_bytes(b"")
    assert parse_source(str(video)) == str(video)
    with pytest.raises(CameraError, match="no such file"):
        parse_source(str(tmp_path / "missing.avi"))


def test_a_video_file_plays_at_its_rate_and_ends(renders, tmp_path):
    """Six frames at 20 fps: delivered about 50 ms apart, each detected where it was
    rendered (JPEG leaves < 0.5 px); after the last one no new frame comes."""
    images, intrinsics = renders
    path = tmp_path / "sphere.avi"
    writer = cv2.VideoWriter(
        str(path), cv2.VideoWriter_fourcc(*"MJPG"), 20.0, (intrinsics.width, intrinsics.height)
    )
    for image in images:
        writer.write(cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    writer.release()
    calibration = tmp_path / "eye.json"
    record = calibration_of(intrinsics)
    save_intrinsics(calibration, record.K, record.distortion, record.image_size)
    with OpenCVCamera(str(path), load_intrinsics(calibration), WallClock()) as camera:
        assert camera.intrinsics.f == pytest.approx(intrinsics.f)
        assert camera.intrinsics.cx == pytest.approx(intrinsics.cx)
        assert camera.latest() is None, "nothing before start"
        camera.start(time.monotonic())
        seen = {}
        deadline = time.monotonic() + 5.0
        while not camera.ended and time.monotonic() < deadline:
            frame = camera.latest()
            if frame is not None:
                seen.setdefault(frame.index, frame)
            time.sleep(0.002)
        assert camera.ended
        assert sorted(seen) == list(range(6))
    stamps = np.array([seen[i].time_s for i in range(6)])
    np.testing.assert_allclose(np.diff(stamps), 0.05, atol=0.02)
    for i, image in enumerate(images):
        expected = detect_sphere(image).center
        found = detect_sphere(seen[i].image).center
        assert np.linalg.norm(found - expected) < 0.5, i


def test_a_distorted_lens_is_undistorted_to_the_ideal_pinhole(renders):
    """The sphere 130 px right of centre, seen through a barrel lens: raw, its centre is
    3.5 px off; remapped by the camera source it is within 0.5 px of the ideal image's
    (0.41 px measured: what is left is the two bilinear resamplings of a hard-edged
    silhouette, the test's lens and the source's undistortion, where the lens
    magnifies one side of the ellipse more than the other)."""
    images, intrinsics = renders
    ideal = images[-1]
    K = to_opencv_camera_matrix(intrinsics.matrix)
    distorted = distort_image(ideal, K, DISTORTION)
    expected = detect_sphere(ideal).center
    raw_error = np.linalg.norm(detect_sphere(distorted).center - expected)
    assert raw_error > 3.0, f"the lens moves it {raw_error:.2f} px"
    bgr = cv2.cvtColor(distorted, cv2.COLOR_RGB2BGR)
    calibration = calibration_of(intrinsics, DISTORTION)
    camera = OpenCVCamera(0, calibration, capture_factory=lambda source: FakeCapture([bgr]))
    try:
        camera.start(time.monotonic())
        deadline = time.monotonic() + 2.0
        while (frame := camera.latest()) is None or frame.index < 3:
            assert time.monotonic() < deadline
            time.sleep(0.005)
    finally:
        camera.close()
    assert camera.intrinsics == intrinsics
    error = np.linalg.norm(detect_sphere(frame.image).center - expected)
    assert error < 0.5, f"undistorted: {error:.3f} px (raw {raw_error:.2f} px)"


def test_a_source_that_does_not_fit_its_calibration_is_refused(renders):
    images, intrinsics = renders
    small = IntrinsicsRecord(np.eye(3) * 300.0 + np.diag([0, 0, -299.0]), np.zeros(5), (320, 240))
    bgr = cv2.cvtColor(images[0], cv2.COLOR_RGB2BGR)
    with pytest.raises(CameraError, match="640x480 frames but its calibration is for 320x240"):
        OpenCVCamera(0, small, capture_factory=lambda source: FakeCapture([bgr]))
