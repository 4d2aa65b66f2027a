r"""The simulated acquisition: the arm moves through varied poses before the board and
the eye camera takes one image at each, with the robot's pose, as on a real arm.

:func:`collect_views` adds the board to a scene (:mod:`.board_scene`), draws board
poses (:mod:`.view_poses`), reaches each with the camera's inverse kinematics
(mink's, :class:`~qp_servo.robots.inverse_kinematics.CameraPoseIK`, within the joint
limits, from the start pose; a free camera is placed directly), keeps the poses that
are reachable within the joint limits and show at least the distribution's
``min_visible`` share of the board through the lens,
renders them (through the distortion, :class:`~qp_servo.rendering.distorted.
DistortedRenderer`, when one is given), detects the board in each image for the
coverage report (:mod:`qp_servo.calibration.coverage`) and writes the calibration folder
(:mod:`qp_servo.calibration.dataset`): ``view_000.png``..., ``poses.json`` with the
pose of the mount's parent frame in the robot's base frame at each view, and the
simulation's truth, ``truth_intrinsics.json`` and ``truth_mount.json``, for checking
a calibration (a real acquisition has none).

Frames: the **parent** is the arm's ``flange`` site when the scene has one, else the
camera's body (for a free camera, its mocap body); the **base** is the body the first
controlled joint's body hangs from: the arm's fixed base body when the MJCF has one
(the FR3 scenes' ``base``), else ``world`` (an arm whose first link hangs from the world
body, as in ``sphere_tracking``, and a free camera). Either is fixed, which is all a
hand-eye calibration needs. The true mount is the camera's optical frame in the parent
frame.

Deterministic for a seed: the poses come from one seeded generator, the inverse
kinematics starts every view from the start pose.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from ..calibration.board import CalibrationBoard
from ..calibration.coverage import Coverage, image_coverage
from ..calibration.dataset import POSES_FILE, View, save_poses, write_image
from ..calibration.detection import detect_board
from ..calibration.errors import CalibrationError
from ..calibration.files import save_mount
from ..calibration.transforms import invert
from ..camera import CameraIntrinsics, camera_id, optical_pose
from ..lens import Lens
from ..rendering.distorted import DistortedRenderer
from ..rendering.renderer import EyeRenderer
from ..robots import ArmRobot, FreeCamera, FreeCameraKinematics
from ..robots.inverse_kinematics import CameraPoseIK
from ..scene.contract import Scene, reset_to_home
from .board_scene import DEFAULT_DISTANCE_M, board_model
from .view_poses import ViewDistribution, propose_view, visible_fraction

#: IK steps to reach a view from the start pose (mink's, each a small QP).
IK_ITERATIONS = 300

#: The truth files :func:`collect_views` writes beside the views.
TRUTH_INTRINSICS = "truth_intrinsics.json"
TRUTH_MOUNT = "truth_mount.json"
#: Draws per requested view before the acquisition gives up.
ATTEMPTS_PER_VIEW = 50
#: The arm's site taken as the mount's parent frame when the scene has it.
FLANGE_SITE = "flange"


@dataclass(frozen=True)
class Frame:
    """A named frame of a model: a site or a body (``kind`` ``"site"`` or ``"body"``)."""

    name: str
    kind: str
    index: int

    def pose(self, data: mujoco.MjData) -> np.ndarray:
        """4x4 world pose of the frame in ``data`` (after a forward pass)."""
        out = np.eye(4)
        if self.kind == "site":
            out[:3, :3] = data.site_xmat[self.index].reshape(3, 3)
            out[:3, 3] = data.site_xpos[self.index]
        else:
            out[:3, :3] = data.xmat[self.index].reshape(3, 3)
            out[:3, 3] = data.xpos[self.index]
        return out


@dataclass(frozen=True)
class Acquisition:
    """What :func:`collect_views` wrote and the truth it knows.

    Attributes:
        folder: The calibration folder.
        images: The views' file names, in order.
        parent: The mount's parent frame name.
        base: The base frame name.
        lens: The true camera (the MuJoCo camera's pinhole and the distortion).
        parent_T_camera: The true mount, 4x4, optical frame to parent frame, m.
        world_T_board: The board's pose, 4x4, m.
        attempts: Poses drawn to find the views.
        visible: (N,) the share of the board's corners in each view.
        coverage: The image cells the corners detected in the written images fall in
            (:func:`~qp_servo.calibration.coverage.image_coverage`:
            ``coverage.uncovered_corners`` names the image corners no view reached).
    """

    folder: Path
    images: tuple[str, ...]
    parent: str
    base: str
    lens: Lens
    parent_T_camera: np.ndarray
    world_T_board: np.ndarray
    attempts: int
    visible: np.ndarray = field(repr=False)
    coverage: Coverage | None = field(default=None, repr=False)


def mount_frames(scene: Scene, model: mujoco.MjModel) -> tuple[Frame, Frame]:
    """The (parent, base) frames of the module docstring, in ``model``."""
    camera_body = int(model.cam_bodyid[camera_id(model, scene.camera)])
    if scene.robot == "free-camera":
        return Frame(model.body(camera_body).name, "body", camera_body), Frame("world", "body", 0)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, FLANGE_SITE)
    if site >= 0:
        parent = Frame(FLANGE_SITE, "site", site)
    else:
        parent = Frame(model.body(camera_body).name, "body", camera_body)
    first_body = int(model.jnt_bodyid[model.joint(scene.joints[0]).id])
    base = int(model.body_parentid[first_body])
    return parent, Frame(model.body(base).name or "world", "body", base)


def collect_views(
    scene: Scene,
    views: int,
    out: str | Path,
    distortion: object = None,
    seed: int = 0,
    board: CalibrationBoard | None = None,
    blur_px: float = 0.0,
    distance_m: float = DEFAULT_DISTANCE_M,
    size: tuple[int, int] | None = None,
    supersample: int = 1,
    distribution: ViewDistribution | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Acquisition:
    """Acquire ``views`` images of the board with the scene's eye camera (module
    docstring) and write the calibration folder ``out`` (created if needed).

    Args:
        scene: An arm or free-camera scene.
        views: Number of views, >= 1.
        out: The folder to write.
        distortion: ``(k1, k2, p1, p2[, k3])`` of the lens the images are seen through
            (None: an ideal pinhole).
        seed: Seeds the poses.
        board: The board (default :class:`CalibrationBoard()`).
        blur_px: Standard deviation of a Gaussian lens blur applied to each image, px
            (0: none).
        distance_m: The board's distance from the camera at the start pose, m.
        size: ``(width, height)`` of the images, px (default: the camera's resolution).
        supersample: Render at this many times the resolution and average each block
            of pixels (``cv2.INTER_AREA``), as a sensor integrates the light over its
            pixels; 1: MuJoCo's point-sampled render.
        distribution: The views' distribution (default :class:`ViewDistribution()`).
        progress: Called with (views done, views) after each view.

    Raises:
        CalibrationError: Fewer than 1 view, a negative blur, a distortion that folds
            the image, an unwritable folder, or too few reachable poses.
    """
    if views < 1:
        raise CalibrationError(f"at least 1 view is needed, got {views}")
    if not blur_px >= 0.0:
        raise CalibrationError(f"the blur must be >= 0 px, got {blur_px}")
    board = CalibrationBoard() if board is None else board
    distribution = ViewDistribution() if distribution is None else distribution
    folder = Path(out)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise CalibrationError(f"cannot create {folder}: {error.strerror}") from None
    width, height = (None, None) if size is None else size
    model, world_T_board = board_model(scene, board, distance_m)
    intrinsics = CameraIntrinsics.from_model(model, scene.camera, width, height)
    lens = Lens.from_intrinsics(intrinsics, distortion)
    lens.check_invertible()
    data = mujoco.MjData(model)
    reset_to_home(model, data)
    parent, base = mount_frames(scene, model)
    placer = _Placer(scene, model)
    rng = np.random.default_rng(seed)
    if supersample < 1:
        raise CalibrationError(f"supersample must be >= 1, got {supersample}")
    fine = (supersample * intrinsics.width, supersample * intrinsics.height)
    records, images, visible, attempts = [], [], [], 0
    detected: list[np.ndarray] = []
    with _renderer(model, lens, fine, scene.camera) as renderer:
        while len(records) < views:
            if attempts >= ATTEMPTS_PER_VIEW * views:
                raise _too_few(scene, len(records), views, attempts)
            attempts += 1
            camera_T_board = propose_view(lens, board, len(records), rng, distribution)
            world_T_camera = world_T_board @ invert(camera_T_board)
            if not placer.place(data, world_T_camera):
                continue
            actual = _camera_pose(model, data, scene.camera)
            seen = visible_fraction(lens, board, invert(actual) @ world_T_board)
            if seen < distribution.min_visible:
                continue
            name = f"view_{len(records):03d}.png"
            image = _image(renderer, data, lens, supersample, blur_px)
            write_image(folder / name, image)
            detection = detect_board(image, board)
            if detection is not None:
                detected.append(detection.image_points)
            world_T_parent = parent.pose(data)
            records.append(View(name, invert(base.pose(data)) @ world_T_parent))
            images.append(name)
            visible.append(seen)
            mount = invert(world_T_parent) @ actual
            if progress is not None:
                progress(len(records), views)
    save_poses(folder / POSES_FILE, parent.name, base.name, records, board)
    lens.save(folder / TRUTH_INTRINSICS)
    save_mount(folder / TRUTH_MOUNT, parent.name, mount)
    return Acquisition(
        folder=folder,
        images=tuple(images),
        parent=parent.name,
        base=base.name,
        lens=lens,
        parent_T_camera=mount,
        world_T_board=world_T_board,
        attempts=attempts,
        visible=np.array(visible),
        coverage=image_coverage(detected, lens.size),
    )


def _too_few(scene: Scene, found: int, views: int, attempts: int) -> CalibrationError:
    """The error of an acquisition that drew too many poses for too few views."""
    return CalibrationError(
        f"scene {scene.name}: only {found} of {views} views reachable with the board in "
        f"view after {attempts} poses drawn; move the board (--distance) or ask for fewer "
        "views"
    )


def _renderer(model: mujoco.MjModel, lens: Lens, size: tuple[int, int], camera: str):
    """The eye's renderer at ``size``: through the lens when it distorts."""
    if lens.distorted:
        return DistortedRenderer(model, lens.distortion, *size, camera)
    return EyeRenderer(model, *size, camera)


def _camera_pose(model: mujoco.MjModel, data: mujoco.MjData, camera: str) -> np.ndarray:
    """The optical frame's 4x4 world pose in ``data``."""
    rotation, position = optical_pose(model, data, camera)
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = rotation, position
    return pose


def _image(renderer, data: mujoco.MjData, lens: Lens, supersample: int, blur_px: float):
    """A view's image: rendered, averaged down from a supersampled render, blurred."""
    image = renderer.render(data)
    if supersample > 1:
        image = cv2.resize(image, lens.size, interpolation=cv2.INTER_AREA)
    if blur_px > 0.0:
        image = cv2.GaussianBlur(image, (0, 0), blur_px)
    return image


class _Placer:
    """Puts the camera's optical frame at a world pose: inverse kinematics from the
    start pose for an arm, the mocap body for a free camera."""

    def __init__(self, scene: Scene, model: mujoco.MjModel) -> None:
        self.model = model
        self.home = scene.home.copy()
        if scene.robot == "free-camera":
            kinematics = FreeCameraKinematics()
            self.robot = FreeCamera(model, scene.camera, kinematics)
            self.kinematics = None
        else:
            self.kinematics = scene.kinematics(kinematic=True)
            self.robot = ArmRobot(model, self.kinematics, scene.camera, None)
            # Views anywhere within the limits (no QP margin): the arm is only posed.
            self.ik = CameraPoseIK(self.kinematics, self.home, margin=0.0)

    def place(self, data: mujoco.MjData, world_T_camera: np.ndarray) -> bool:
        """Move the robot in ``data`` (forward pass done); False when unreachable."""
        rotation, position = world_T_camera[:3, :3], world_T_camera[:3, 3]
        if self.kinematics is None:
            q = np.concatenate([position, Rotation.from_matrix(rotation).as_rotvec()])
        else:
            q = self.ik.solve(rotation, position, self.home, IK_ITERATIONS)
            if q is None:
                return False
        self.robot.reset(data, q)
        mujoco.mj_forward(self.model, data)
        return True
