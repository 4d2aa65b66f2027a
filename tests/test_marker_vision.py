"""The marker texture, the marker scenes and the marker detector, against the exact
projection of the marker's corners at the target body's pose."""

import time

import cv2
import mujoco
import numpy as np
import pytest

from qp_servo.camera import optical_pose, world_to_camera
from qp_servo.exceptions import InvalidDescriptor, InvalidImage, SceneError
from qp_servo.rendering.renderer import EyeRenderer
from qp_servo.scene.files import scenes_dir
from qp_servo.targets.marker.detector import (
    DEFAULT_BORDER_PX,
    MarkerDetector,
    detect_marker,
    marker_size_from_model,
)
from qp_servo.targets.marker.geometry import marker_corners
from qp_servo.targets.marker.texture import (
    DEFAULT_DICTIONARY,
    QUIET_ZONE_CELLS,
    SCENE_MARKER_SIZE,
    marker_cells,
    marker_image,
    texture_name,
    write_marker_texture,
    write_scene_texture,
)

SIZE = 0.10


def _model(name: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(scenes_dir() / f"{name}.xml"))


def _home(model: mujoco.MjModel) -> mujoco.MjData:
    data = mujoco.MjData(model)
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    if key >= 0:
        mujoco.mj_resetDataKeyframe(model, data, key)
    mujoco.mj_forward(model, data)
    return data


def _rotation(axis, angle: float) -> np.ndarray:
    quat, mat = np.zeros(4), np.zeros(9)
    mujoco.mju_axisAngle2Quat(quat, np.asarray(axis, dtype=float), angle)
    mujoco.mju_quat2Mat(mat, quat)
    return mat.reshape(3, 3)


class View:
    """The free camera scene: place the marker in the optical frame, render, and the
    exact image of its corners."""

    def __init__(self) -> None:
        self.model = _model("free_camera_marker")
        self.data = _home(self.model)
        self.eye = EyeRenderer(self.model)
        self.k = self.eye.intrinsics
        self.cam_r, self.cam_p = optical_pose(self.model, self.data)
        self.body = self.model.body("target").id
        self.mocap = int(self.model.body_mocapid[self.body])

    def place(self, rotation: np.ndarray, position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Marker at (rotation, position) in the optical frame: (image, exact corners)."""
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, (self.cam_r @ rotation).ravel())
        self.data.mocap_pos[self.mocap] = self.cam_p + self.cam_r @ position
        self.data.mocap_quat[self.mocap] = quat
        mujoco.mj_forward(self.model, self.data)
        return self.eye.render(self.data), self.exact()

    def exact(self) -> np.ndarray:
        """Corners of the target body's pose (not the requested one) projected."""
        rot = self.data.xmat[self.body].reshape(3, 3)
        world = self.data.xpos[self.body] + marker_corners(SIZE) @ rot.T
        return self.k.project(world_to_camera(world, self.cam_r, self.cam_p))


@pytest.fixture(scope="module")
def view():
    v = View()
    yield v
    v.eye.close()


def _random_pose(rng: np.random.Generator, k, margin: float = 15.0):
    """Distance 0.4-1.5 m, tilt up to 50 deg about a random in-plane axis, any roll,
    all corners ``margin`` px inside the image."""
    while True:
        z = rng.uniform(0.4, 1.5)
        tilt, phi = np.deg2rad(rng.uniform(0, 50)), rng.uniform(0, 2 * np.pi)
        roll = rng.uniform(0, 2 * np.pi)
        rot = _rotation([np.cos(phi), np.sin(phi), 0.0], tilt) @ _rotation([0, 0, 1], roll)
        pos = np.array(
            [rng.uniform(-0.6, 0.6) * z * k.cx / k.f, rng.uniform(-0.6, 0.6) * z * k.cy / k.f, z]
        )
        uv = k.project(pos + marker_corners(SIZE) @ rot.T)
        if k.contains(uv, margin).all():
            return rot, pos


# --- texture ------------------------------------------------------------------------


def test_committed_texture_is_what_the_code_makes(tmp_path):
    committed = cv2.imread(str(scenes_dir() / texture_name()), cv2.IMREAD_UNCHANGED)
    assert committed is not None and committed.ndim == 2
    np.testing.assert_array_equal(committed, marker_image())
    again = cv2.imread(str(write_scene_texture(tmp_path)), cv2.IMREAD_UNCHANGED)
    np.testing.assert_array_equal(again, committed)


def test_texture_layout():
    cells = marker_cells()
    image = marker_image(pixels=8 * cells, quiet_zone=2)
    assert DEFAULT_DICTIONARY == "DICT_APRILTAG_36h11" and cells == 8
    assert image.shape == (8 * (cells + 4), 8 * (cells + 4))
    assert (image[:16] == 255).all() and (image[:, -16:] == 255).all()  # Quiet zone.
    assert (image[16:24, 16:-16] == 0).all()  # Black border cell.
    small = marker_image("DICT_4X4_50", 3, pixels=60)
    assert small.shape == (80, 80)


def test_bad_dictionary_and_id(tmp_path):
    with pytest.raises(InvalidDescriptor, match="unknown marker dictionary"):
        marker_image("DICT_5X4_50")
    with pytest.raises(InvalidDescriptor, match="out of range"):
        write_marker_texture(tmp_path / "x.png", "DICT_4X4_50", 50)
    with pytest.raises(InvalidDescriptor, match="out of range"):
        MarkerDetector(marker_id=-1)
    with pytest.raises(InvalidDescriptor, match="integer"):
        detect_marker(np.zeros((8, 8), np.uint8), marker_id=True)
    with pytest.raises(InvalidDescriptor, match="unknown marker dictionary"):
        detect_marker(np.zeros((8, 8), np.uint8), dictionary="nope")
    with pytest.raises(ValueError, match="multiple"):
        marker_image(pixels=100)
    with pytest.raises(InvalidImage):
        detect_marker(np.zeros((8, 8, 3), np.float32))
    with pytest.raises(InvalidImage):
        detect_marker(np.zeros((8, 8, 4), np.uint8))


# --- scenes -------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["marker_tracking", "free_camera_marker"])
def test_scene_marker_faces_the_eye_at_home(name):
    model = _model(name)
    data = _home(model)
    assert marker_size_from_model(model) == pytest.approx(SCENE_MARKER_SIZE) == SIZE
    geom = model.geom("marker")
    assert geom.bodyid[0] == model.body("target").id
    half = SIZE / 2 * (marker_cells() + 2 * QUIET_ZONE_CELLS) / marker_cells()
    np.testing.assert_allclose(geom.size[:2], [half, half])
    assert geom.pos[2] == pytest.approx(geom.size[2])  # Textured face at body z = 0.
    detector = MarkerDetector.from_model(model)
    assert (detector.dictionary, detector.marker_id) == ("DICT_APRILTAG_36h11", 0)

    rot, pos = optical_pose(model, data)
    body = model.body("target").id
    marker_rot = rot.T @ data.xmat[body].reshape(3, 3)
    np.testing.assert_allclose(marker_rot, np.eye(3), atol=1e-7)  # Upright, facing.
    np.testing.assert_allclose(world_to_camera(data.xpos[body], rot, pos), [0, 0, 0.8], atol=1e-7)
    with EyeRenderer(model) as eye:
        found = detector(eye.render(data))
        f = eye.intrinsics.f
    assert found is not None and not found.partial
    a = 0.5 * f * SIZE / 0.8
    expected = np.array(
        [[320 - a, 240 - a], [320 + a, 240 - a], [320 + a, 240 + a], [320 - a, 240 + a]]
    )
    np.testing.assert_allclose(found.corners, expected, atol=0.2)


def test_marker_size_missing_is_a_scene_error():
    with pytest.raises(SceneError, match="marker_size"):
        marker_size_from_model(_model("free_camera_sphere"))


# --- detection accuracy -------------------------------------------------------------


@pytest.mark.slow
def test_corner_accuracy_over_random_poses(view):
    rng = np.random.default_rng(11)
    detector = MarkerDetector()
    errors, seconds = [], 0.0
    for _ in range(120):
        image, exact = view.place(*_random_pose(rng, view.k))
        start = time.perf_counter()
        found = detector(image)
        seconds += time.perf_counter() - start
        assert found is not None and not found.partial and found.marker_id == 0
        errors.append(np.linalg.norm(found.corners - exact, axis=1))
    errors = np.array(errors)
    print(
        f"\ncorner error over {len(errors)} poses: median {np.median(errors):.3f} px, "
        f"max {errors.max():.3f} px; {1000 * seconds / len(errors):.2f} ms per frame"
    )
    # Measured: median 0.005 px, max 0.18 px (0.014 / 0.15 px with the crossing line
    # alone, before the edge model fit).
    assert np.median(errors) < 0.01
    assert errors.max() < 0.2


def test_corner_accuracy_near_the_textbook_goal(view):
    """Within 5 mm sideways, 10 mm in depth and 3 deg of the textbook goal (0.8 m ahead,
    facing, upright) the
    sides are nearly aligned with the pixel grid, where the half-way crossing alone
    was biased by up to 0.1 px (median 0.12, max 0.26 px over these views); with the
    edge model fit measured median 0.009 px, max 0.042 px."""
    rng = np.random.default_rng(3)
    detector = MarkerDetector()
    errors = []
    for _ in range(20):
        axis = [rng.normal(), rng.normal(), 0.0]
        rot = _rotation([0, 0, 1], rng.uniform(-0.05, 0.05)) @ _rotation(axis, rng.uniform(0, 0.02))
        pos = np.r_[rng.uniform(-0.005, 0.005, 2), 0.8 + rng.uniform(-0.01, 0.01)]
        image, exact = view.place(rot, pos)
        found = detector(image)
        assert found is not None
        errors.append(np.linalg.norm(found.corners - exact, axis=1))
    errors = np.array(errors)
    print(f"\nnear the goal: median {np.median(errors):.3f} px, max {errors.max():.3f} px")
    assert np.median(errors) < 0.02 and errors.max() < 0.05


@pytest.mark.parametrize("quarter_turns", [0, 1, 2, 3])
def test_corner_order_follows_the_marker_under_in_plane_rotation(view, quarter_turns):
    roll = _rotation([0, 0, 1], quarter_turns * np.pi / 2)
    image, exact = view.place(roll, np.array([0.02, -0.01, 0.7]))
    found = detect_marker(image)
    assert found is not None
    np.testing.assert_allclose(found.corners, exact, atol=0.2)
    # The printed top-left corner moves round the image as the marker turns
    # (clockwise in the image for a positive turn about the optical axis).
    image_quadrant = ["top-left", "top-right", "bottom-right", "bottom-left"]
    tl = found.corners[0] - found.center
    where = ("bottom" if tl[1] > 0 else "top") + "-" + ("right" if tl[0] > 0 else "left")
    assert where == image_quadrant[quarter_turns]


# --- partial, absent ----------------------------------------------------------------


def test_partial_near_the_border(view):
    image, exact = view.place(np.eye(3), np.array([0.0, 0.0, 0.7]))
    found = detect_marker(image)
    assert found is not None and not found.partial
    margin = float(np.min(np.r_[exact.ravel(), 640 - exact[:, 0], 480 - exact[:, 1]]))
    assert detect_marker(image, border_px=margin + 1.0).partial
    assert not detect_marker(image, border_px=margin - 1.0).partial

    # The marker's left edge 2 px from the image's left border.
    z = 0.7
    half = 0.5 * SIZE
    x = (2.0 - view.k.cx) * z / view.k.f + half
    image, exact = view.place(np.eye(3), np.array([x, 0.0, z]))
    assert exact[:, 0].min() == pytest.approx(2.0, abs=0.05)
    found = detect_marker(image)
    assert found is not None and found.partial
    assert exact[:, 0].min() < DEFAULT_BORDER_PX


def test_no_detection_without_the_marker(view):
    view.data.mocap_pos[view.mocap] = view.cam_p - view.cam_r[:, 2]  # Behind the camera.
    mujoco.mj_forward(view.model, view.data)
    assert detect_marker(view.eye.render(view.data)) is None
    assert detect_marker(np.full((480, 640, 3), 128, np.uint8)) is None
    image, _ = view.place(np.eye(3), np.array([0.0, 0.0, 0.8]))
    assert detect_marker(image) is not None
    assert MarkerDetector(marker_id=1)(image) is None  # Another id of the dictionary.
    assert detect_marker(image, dictionary="DICT_4X4_50") is None
