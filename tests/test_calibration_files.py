"""Calibration files: JSON and OpenCV YAML intrinsics, the mount JSON, their pixel
conventions, and one-line refusals of malformed files."""

import json

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from qp_servo.calibration import (
    CalibrationError,
    load_intrinsics,
    load_mount,
    load_opencv_yaml,
    load_poses,
    save_intrinsics,
    save_mount,
    save_opencv_yaml,
)
from qp_servo.calibration.transforms import pose

K = np.array([[620.25, 0.0, 322.3], [0.0, 615.5, 238.7], [0.0, 0.0, 1.0]])
DIST = np.array([-0.25, 0.08, 0.001, -0.0005, 0.002])


def test_intrinsics_json_round_trip_in_qp_servos_convention(tmp_path):
    path = tmp_path / "eye.json"
    save_intrinsics(path, K, DIST, (640, 480), rms_px=0.07)
    data = json.loads(path.read_text())
    assert data["pixel_origin"] == "corner"
    assert (data["width"], data["height"], data["fx"], data["fy"]) == (640, 480, 620.25, 615.5)
    # The file is in qp_servo's convention: OpenCV's principal point + 0.5 px.
    assert data["cx"] == pytest.approx(322.8) and data["cy"] == pytest.approx(239.2)
    assert data["distortion"] == pytest.approx(list(DIST)) and data["rms_px"] == 0.07
    record = load_intrinsics(path)
    np.testing.assert_allclose(record.K, K, atol=1e-12)  # Back in OpenCV's.
    np.testing.assert_allclose(record.distortion, DIST)
    assert record.image_size == (640, 480) and record.rms_px == 0.07
    assert record.K_qp_servo[0, 2] == pytest.approx(322.8)


def test_intrinsics_json_written_by_hand(tmp_path):
    path = tmp_path / "hand.json"
    fields = {"width": 640, "height": 480, "fx": 600, "fy": 600, "cx": 320, "cy": 240}
    path.write_text(json.dumps({"pixel_origin": "corner", **fields, "distortion": [0, 0, 0, 0]}))
    record = load_intrinsics(path)
    assert (record.K[0, 2], record.K[1, 2]) == (319.5, 239.5) and record.rms_px is None
    np.testing.assert_array_equal(record.distortion, np.zeros(5))
    path.write_text(json.dumps({"pixel_origin": "centre", **fields, "distortion": [0] * 5}))
    assert load_intrinsics(path).K[0, 2] == 320.0


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"pixel_origin": None}, "missing field 'pixel_origin'"),
        ({"pixel_origin": "top-left"}, "field 'pixel_origin' must be 'corner'"),
        ({"fx": None}, "missing field 'fx'"),
        ({"fx": -600.0}, "field 'fx' must be positive"),
        ({"cy": "240"}, "field 'cy' must be a finite number, got '240'"),
        ({"width": 640.5}, "field 'width' must be a positive integer"),
        ({"distortion": [0.1, 0.2]}, "field 'distortion' must be a list of 4 or 5 numbers"),
        ({"distortion": [0, 0, "x", 0, 0]}, r"field 'distortion\[2\]' must be a finite number"),
        ({"rms_px": True}, "field 'rms_px' must be a finite number"),
        ({"distortion_model": "fisheye"}, "field 'distortion_model' must be 'opencv'"),
    ],
)
def test_malformed_intrinsics_json_names_file_and_field(tmp_path, change, message):
    path = tmp_path / "bad.json"
    save_intrinsics(path, K, DIST, (640, 480), rms_px=0.1)
    data = json.loads(path.read_text())
    for key, value in change.items():
        if value is None:
            del data[key]
        else:
            data[key] = value
    path.write_text(json.dumps(data))
    with pytest.raises(CalibrationError, match=message) as refusal:
        load_intrinsics(path)
    assert str(refusal.value).startswith(f"intrinsics file {path}: ")
    assert "\n" not in str(refusal.value)


def test_unreadable_intrinsics_files(tmp_path):
    with pytest.raises(CalibrationError, match=r"missing\.json: cannot be read"):
        load_intrinsics(tmp_path / "missing.json")
    path = tmp_path / "broken.json"
    path.write_text('{"width": 640,\n "height": }')
    with pytest.raises(CalibrationError, match=r"broken\.json: not valid JSON \(line 2, column 12"):
        load_intrinsics(path)
    path.write_text("[1, 2]")
    with pytest.raises(CalibrationError, match="must hold a JSON object, got list"):
        load_intrinsics(path)


def test_opencv_yaml_round_trip(tmp_path):
    path = tmp_path / "camera.yml"
    save_opencv_yaml(path, K, DIST, (640, 480), rms_px=0.07)
    text = path.read_text()
    for node in ("camera_matrix", "distortion_coefficients", "image_width", "image_height"):
        assert f"{node}:" in text
    record = load_opencv_yaml(path)
    np.testing.assert_allclose(record.K, K)  # OpenCV's convention in and out.
    np.testing.assert_allclose(record.distortion, DIST)
    assert record.image_size == (640, 480) and record.rms_px == pytest.approx(0.07)
    # Through JSON, the same camera in qp_servo's convention.
    save_intrinsics(tmp_path / "camera.json", record.K, record.distortion, record.image_size)
    assert json.loads((tmp_path / "camera.json").read_text())["cx"] == pytest.approx(322.8)


def test_reads_the_yaml_of_opencvs_calibration_sample_and_of_opencv_4(tmp_path):
    """OpenCV 4 wrote '%YAML:1.0' headers, 5x1 distortion and more nodes than we read."""
    path = tmp_path / "out_camera_data.yml"
    path.write_text(
        '%YAML:1.0\n---\ncalibration_time: "Thu 17 Dec 2026"\nnr_of_frames: 25\n'
        "image_width: 1280\nimage_height: 720\nflags: 0\n"
        "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
        "   data: [ 900., 0., 639.5, 0., 905., 359.5, 0., 0., 1. ]\n"
        "distortion_coefficients: !!opencv-matrix\n   rows: 5\n   cols: 1\n   dt: d\n"
        "   data: [ -0.1, 0.02, 0., 0., 0. ]\navg_reprojection_error: 0.31\n"
    )
    record = load_opencv_yaml(path)
    assert record.image_size == (1280, 720) and record.rms_px == pytest.approx(0.31)
    assert (record.K[0, 2], record.K_qp_servo[0, 2]) == (639.5, 640.0)
    np.testing.assert_allclose(record.distortion, [-0.1, 0.02, 0, 0, 0])


def test_malformed_opencv_yaml_names_file_and_node(tmp_path):
    path = tmp_path / "bad.yml"
    storage = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    storage.write("image_width", 640)
    storage.write("camera_matrix", K)
    storage.write("distortion_coefficients", DIST.reshape(5, 1))
    storage.release()
    with pytest.raises(CalibrationError, match=r"bad\.yml: missing node 'image_height'"):
        load_opencv_yaml(path)
    storage = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    storage.write("image_width", 640)
    storage.write("image_height", 480)
    storage.write("camera_matrix", 3)
    storage.write("distortion_coefficients", DIST.reshape(5, 1))
    storage.release()
    with pytest.raises(CalibrationError, match="node 'camera_matrix' must be an !!opencv-matrix"):
        load_opencv_yaml(path)
    storage = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    storage.write("image_width", 640)
    storage.write("image_height", 480)
    storage.write("camera_matrix", K)
    storage.write("distortion_coefficients", np.r_[DIST, 0.3, 0, 0].reshape(8, 1))
    storage.release()
    with pytest.raises(CalibrationError, match="distortion_coefficients uses OpenCV's rational"):
        load_opencv_yaml(path)
    path.write_text("%YAML:1.0\n: [ garbage")
    with pytest.raises(CalibrationError, match=r"bad\.yml: cv2\.FileStorage cannot parse it"):
        load_opencv_yaml(path)
    with pytest.raises(CalibrationError, match=r"none\.yml: cannot be read"):
        load_opencv_yaml(tmp_path / "none.yml")


def test_mount_json_round_trip(tmp_path):
    path = tmp_path / "mount.json"
    flange_T_camera = pose(np.array([0.1, -0.2, 1.4]), [0.03, -0.05, 0.08])
    save_mount(path, "flange", flange_T_camera)
    data = json.loads(path.read_text())
    assert data["parent"] == "flange" and data["camera_frame"] == "optical"
    assert data["translation_m"] == pytest.approx([0.03, -0.05, 0.08])
    w, x, y, z = data["quaternion_wxyz"]
    expected = Rotation.from_rotvec([0.1, -0.2, 1.4]).as_quat()  # scipy: x, y, z, w.
    assert [x, y, z, w] == pytest.approx(list(expected)) and w > 0
    record = load_mount(path)
    assert record.parent == "flange"
    np.testing.assert_allclose(record.parent_T_camera, flange_T_camera, atol=1e-12)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"parent": ""}, "field 'parent' must be a non-empty string"),
        ({"translation_m": [0.1, 0.2]}, "field 'translation_m' must be a list of 3 numbers"),
        ({"quaternion_wxyz": [1.0, 0.0, 0.0, 0.1]}, "must be a unit quaternion, got norm 1.00499"),
        ({"quaternion_wxyz": None}, "missing field 'quaternion_wxyz'"),
        ({"camera_frame": "mujoco"}, "field 'camera_frame' must be 'optical'"),
    ],
)
def test_malformed_mount_json_names_file_and_field(tmp_path, change, message):
    path = tmp_path / "mount.json"
    save_mount(path, "flange", np.eye(4))
    data = json.loads(path.read_text())
    for key, value in change.items():
        if value is None:
            del data[key]
        else:
            data[key] = value
    path.write_text(json.dumps(data))
    with pytest.raises(CalibrationError, match=message) as refusal:
        load_mount(path)
    assert str(refusal.value).startswith(f"mount file {path}: ")


def test_mount_accepts_a_quaternion_rounded_to_four_decimals(tmp_path):
    path = tmp_path / "mount.json"
    rotation = Rotation.from_rotvec([0.3, 0.2, -0.1])
    q = np.round(rotation.as_quat(scalar_first=True), 4)
    path.write_text(
        json.dumps({"parent": "link6", "translation_m": [0, 0, 0.1], "quaternion_wxyz": list(q)})
    )
    record = load_mount(path)
    angle = np.degrees(
        np.linalg.norm(
            (Rotation.from_matrix(record.parent_T_camera[:3, :3]) * rotation.inv()).as_rotvec()
        )
    )
    assert angle < 0.02


def _intrinsics_file(path, **change):
    fields = {"pixel_origin": "corner", "width": 640, "height": 480, "fx": 415.7, "fy": 415.7}
    fields |= {"cx": 320.0, "cy": 240.0, "distortion": [-0.25, 0.08, 0.001, -0.0005, 0.0]}
    path.write_text(json.dumps(fields | change))
    return path


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"cx": 900.0}, r"principal point \(900, 240\) px is outside the 640x480 image"),
        ({"cy": -3.0}, r"principal point \(320, -3\) px is outside"),
        ({"fy": 41.57}, r"fy/fx = 0.1 "),
        ({"fx": 1e300, "fy": 1e300}, "fx 1e\\+300 px is not a focal length for 640x480"),
        ({"fx": 1e-300, "fy": 1e-300}, "fx 1e-300 px is not a focal length"),
        ({"distortion": [-3.0, 0, 0, 0, 0]}, r"distortion \[-3, 0, 0, 0, 0\] folds the image"),
        ({"distortion": [1e6, 0, 0, 0, 0]}, r"pushes the image corner out by a factor"),
        ({"distortion": [-0.4, 0, 0, 0, 0]}, "folds the image: its radial mapping turns back"),
    ],
)
def test_intrinsics_no_camera_has_are_refused_naming_the_value(tmp_path, change, message):
    path = _intrinsics_file(tmp_path / "eye.json", **change)
    with pytest.raises(CalibrationError, match=message) as refusal:
        load_intrinsics(path)
    assert str(refusal.value).startswith(f"intrinsics file {path}: ")
    assert "\n" not in str(refusal.value)


def test_plausible_intrinsics_pass_and_yaml_is_checked_too(tmp_path):
    # A strong barrel lens that stays monotonic, and slightly non-square pixels.
    load_intrinsics(_intrinsics_file(tmp_path / "ok.json", fy=420.0))
    path = tmp_path / "eye.yaml"
    save_opencv_yaml(path, K, np.array([-3.0, 0, 0, 0, 0]), (640, 480))
    with pytest.raises(CalibrationError, match=r"OpenCV YAML file .*eye\.yaml: distortion"):
        load_opencv_yaml(path)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"parent": "target"}, "parent 'target': the target is what the camera looks at"),
        ({"parent": "world"}, "parent 'world': a camera fixed in the world"),
        ({"translation_m": [100.0, 0.0, 0.0]}, "the camera is 100 m from its parent 'flange'"),
        ({"translation_m": [1e299, 0.0, 0.0]}, "the camera is 1e\\+299 m from its parent"),
    ],
)
def test_mounts_no_eye_in_hand_camera_has_are_refused(tmp_path, change, message):
    path = tmp_path / "mount.json"
    data = {"parent": "flange", "translation_m": [0.03, -0.05, 0.08]}
    data |= {"quaternion_wxyz": [1.0, 0.0, 0.0, 0.0]} | change
    path.write_text(json.dumps(data))
    with pytest.raises(CalibrationError, match=message) as refusal:
        load_mount(path)
    assert str(refusal.value).startswith(f"mount file {path}: ")
    with pytest.raises(CalibrationError, match=message):
        save_mount(tmp_path / "out.json", data["parent"], pose(np.zeros(3), data["translation_m"]))
    assert not (tmp_path / "out.json").exists()


def test_files_that_are_not_utf8_are_refused_in_one_line(tmp_path):
    latin = '{"parent": "fl\xe9nge", "translation_m": [0, 0, 0]}'.encode("latin-1")
    readers = ((load_intrinsics, "intrinsics"), (load_mount, "mount"), (load_poses, "poses"))
    for load, kind in readers:
        path = tmp_path / f"{kind}.json"
        path.write_bytes(latin)
        with pytest.raises(CalibrationError, match=r"not UTF-8 text \(byte 14\)") as refusal:
            load(path)
        assert str(refusal.value).startswith(f"{kind} file {path}: ")
        assert "\n" not in str(refusal.value)
