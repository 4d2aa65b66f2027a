r"""Synthetic views of a board through a distorted camera: the test bench of
calibration, without MuJoCo.

:class:`BoardRenderer` renders what a camera with ``K`` and distortion ``dist`` sees of
the board at a pose, the way the simulator would: an ideal pinhole render, then the
lens.

1. **Ideal render.** The board plane maps to the ideal image by the homography
   :math:`H = A\,K_s\,[r_1\ r_2\ t]\,T^{-1}`: :math:`T` takes board metres to texels
   (:meth:`~qp_servo.calibration.board.BoardTexture.texel_from_board`),
   :math:`[r_1\ r_2\ t]` the plane :math:`Z = 0` to the optical frame, :math:`K_s` the
   wider ideal camera of :func:`~qp_servo.calibration.distortion.ideal_render_camera`,
   and :math:`A` scales by the supersampling factor :math:`f` in OpenCV's pixel
   convention, :math:`u_f = f u + (f - 1)/2`. ``cv2.warpPerspective`` draws it on a grey
   background, ``cv2.resize(INTER_AREA)`` averages each :math:`f \times f` block
   (anti-aliasing: edges fall between pixels as a camera's would).
2. **Lens.** :func:`~qp_servo.calibration.distortion.apply_distortion_maps` (maps
   computed once per renderer).
3. **Optics** (optional): a Gaussian point-spread function of ``blur_px`` (px,
   standard deviation), as every real lens has.
4. **Sensor noise** (optional): Gaussian grey-level noise, then rounding to uint8.

The ground truth of a view is :meth:`BoardRenderer.project`: ``cv2.projectPoints``
through the same ``K`` and ``dist``. Pixel coordinates are OpenCV's (integer centres).

:func:`calibration_poses` draws the board poses an intrinsic calibration asks for:
aimed at a 3 x 3 grid over the image (so corners reach its edges, where the
distortion is largest), tilted 20-50 deg about varied axes (the tilt fixes the focal
length), rolled, at distances where the board spans 60-105 % of the image width.
:func:`hand_eye_poses` draws those of a hand-eye calibration: the whole board in
view, turned about random 3-D axes (varied rotation axes between poses).
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from .board import BoardTexture, CalibrationBoard, board_image
from .camera_matrix import check_camera_matrix, check_distortion, check_image_size
from .distortion import (
    DistortionMaps,
    apply_distortion_maps,
    distortion_maps,
    ideal_render_camera,
)
from .errors import CalibrationError
from .transforms import check_pose, pose

#: Fraction of a view's corners that must fall inside the image (8 px from its edges)
#: for :func:`calibration_poses` to keep it.
MIN_VISIBLE_FRACTION = 0.6


class BoardRenderer:
    """Renders a board seen by one camera, at any pose.

    Args:
        board: The board.
        K: 3x3 camera matrix, px, OpenCV's convention.
        dist: (5,) ``(k1, k2, p1, p2, k3)``; ``None`` for an ideal pinhole camera.
        size: ``(width, height)`` of the camera's images, px.
        supersample: Ideal render at ``supersample`` times the resolution, then
            averaged down; >= 1.
        pixels_per_square: Texels per square of the board's texture.
        background: Grey level (0-255) around the board.
        blur_px: Standard deviation of the lens's Gaussian point-spread function, px
            (0: none).
    """

    def __init__(
        self,
        board: CalibrationBoard,
        K: np.ndarray,
        dist: np.ndarray | None,
        size: tuple[int, int],
        supersample: int = 4,
        pixels_per_square: int = 120,
        background: int = 128,
        blur_px: float = 0.0,
    ) -> None:
        if supersample < 1:
            raise CalibrationError(f"supersample must be >= 1, got {supersample}")
        self.board = board
        self.K = check_camera_matrix(K)
        self.dist = check_distortion(dist)
        self.size = check_image_size(size, "size")
        self.supersample = int(supersample)
        self.background = int(background)
        if blur_px < 0.0:
            raise CalibrationError(f"blur_px must be >= 0, got {blur_px}")
        self.blur_px = float(blur_px)
        self.texture: BoardTexture = board_image(board, pixels_per_square)
        self.source_K, self.source_size = ideal_render_camera(self.K, self.dist, self.size)
        self.maps: DistortionMaps = distortion_maps(
            self.K, self.dist, self.size, self.source_K, self.source_size
        )

    def _homography(self, camera_T_board: np.ndarray) -> np.ndarray:
        f = self.supersample
        scale = np.array([[f, 0.0, (f - 1) / 2], [0.0, f, (f - 1) / 2], [0.0, 0.0, 1.0]])
        plane = camera_T_board[:3][:, [0, 1, 3]]
        return scale @ self.source_K @ plane @ np.linalg.inv(self.texture.texel_from_board())

    def in_front(self, camera_T_board: np.ndarray, min_depth_m: float = 0.05) -> bool:
        """Whether the whole textured face is at least ``min_depth_m`` in front of the
        camera (a homography of a plane crossing the camera's plane wraps around)."""
        width, height = self.texture.size_m
        offset = self.texture.margin_px / self.texture.texels_per_m
        face = np.array(
            [
                [x, y, 0.0, 1.0]
                for x in (-offset, width - offset)
                for y in (-offset, height - offset)
            ]
        )
        return bool(
            np.all((check_pose(camera_T_board, "camera_T_board") @ face.T)[2] > min_depth_m)
        )

    def project(self, camera_T_board: np.ndarray, distorted: bool = True) -> np.ndarray:
        """The true image positions of every board corner, (N, 2), px, OpenCV's
        convention, row ``k`` = corner id ``k``; ``distorted=False`` gives the ideal
        pinhole positions."""
        camera_T_board = check_pose(camera_T_board, "camera_T_board")
        rvec = cv2.Rodrigues(camera_T_board[:3, :3])[0]
        dist = self.dist if distorted else np.zeros(5)
        points, _ = cv2.projectPoints(
            self.board.corner_points().reshape(-1, 1, 3), rvec, camera_T_board[:3, 3], self.K, dist
        )
        return points.reshape(-1, 2)

    def render(
        self,
        camera_T_board: np.ndarray,
        noise_std: float = 0.0,
        rng: np.random.Generator | None = None,
    ) -> np.ndarray:
        """The camera's uint8 grey image (H, W) of the board at ``camera_T_board``.

        Args:
            camera_T_board: 4x4, board frame to optical frame, m.
            noise_std: Standard deviation of additive grey-level noise (0-255 scale).
            rng: Noise source (required when ``noise_std > 0``).

        Raises:
            CalibrationError: The board crosses the camera's plane, or noise without
                ``rng``.
        """
        camera_T_board = check_pose(camera_T_board, "camera_T_board")
        if not self.in_front(camera_T_board):
            raise CalibrationError("the board is not entirely in front of the camera")
        f = self.supersample
        width, height = self.source_size
        fine = cv2.warpPerspective(
            self.texture.image,
            self._homography(camera_T_board),
            (width * f, height * f),
            flags=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=self.background,
        )
        ideal = cv2.resize(fine, (width, height), interpolation=cv2.INTER_AREA) if f > 1 else fine
        # Distorting in float keeps the anti-aliased edges' fractions of a grey level.
        image = apply_distortion_maps(
            ideal.astype(np.float32), self.maps, border_value=float(self.background)
        )
        if self.blur_px > 0.0:
            image = cv2.GaussianBlur(image, (0, 0), self.blur_px)
        if noise_std > 0.0:
            if rng is None:
                raise CalibrationError("noise_std > 0 needs an rng (np.random.default_rng(seed))")
            image = image + rng.normal(0.0, noise_std, image.shape).astype(np.float32)
        return np.clip(np.rint(image), 0, 255).astype(np.uint8)


def calibration_poses(
    renderer: BoardRenderer,
    count: int,
    rng: np.random.Generator,
    tilt_deg: tuple[float, float] = (20.0, 50.0),
    roll_deg: float = 23.0,
    fill: tuple[float, float] = (0.6, 1.05),
    max_attempts: int = 10_000,
) -> list[np.ndarray]:
    """``count`` varied ``camera_T_board`` poses for an intrinsic calibration.

    View ``i`` aims the board's centre at cell ``i mod 9`` of a 3 x 3 grid over the
    image (at 20, 50, 80 % of the width and height, jittered by 15 px), tilts the board
    by an angle drawn in ``tilt_deg`` about a random axis of the image plane, rolls it
    by up to ``roll_deg`` about the optical axis, and sets the distance so the
    untilted board would span a fraction drawn in ``fill`` of the image width. A draw
    is kept when the whole board is in front of the camera and at least
    :data:`MIN_VISIBLE_FRACTION` of its corners fall inside the image.

    Args:
        renderer: The camera and board (its ``K``, ``dist``, ``size``).
        count: Number of poses.
        rng: Random source (seeded by the caller).
        tilt_deg: Range of the tilt angle, deg.
        roll_deg: Largest roll about the optical axis, deg.
        fill: Range of the untilted board's width as a fraction of the image width.
        max_attempts: Draws before giving up.

    Returns:
        The poses, 4x4, board frame to optical frame, m.

    Raises:
        CalibrationError: No acceptable pose in ``max_attempts`` draws.
    """
    width, height = renderer.size
    K, board = renderer.K, renderer.board
    centre = np.array([board.size_m[0] / 2, board.size_m[1] / 2, 0.0])
    aims = [(fx * width, fy * height) for fy in (0.2, 0.5, 0.8) for fx in (0.2, 0.5, 0.8)]
    poses: list[np.ndarray] = []
    attempts = 0
    while len(poses) < count:
        attempts += 1
        if attempts > max_attempts:
            raise CalibrationError(
                f"no acceptable calibration pose in {max_attempts} draws: the board "
                f"does not fit the image at fill {fill}"
            )
        aim = np.asarray(aims[len(poses) % len(aims)]) + rng.normal(0.0, 15.0, 2)
        axis = rng.normal(size=2)
        axis /= np.linalg.norm(axis)
        tilt = Rotation.from_rotvec(np.deg2rad(rng.uniform(*tilt_deg)) * np.array([*axis, 0.0]))
        roll = Rotation.from_rotvec([0.0, 0.0, np.deg2rad(rng.uniform(-roll_deg, roll_deg))])
        rotation = (tilt * roll).as_matrix()
        distance = K[0, 0] * board.size_m[0] / (rng.uniform(*fill) * width)
        ray = np.linalg.solve(K, [aim[0], aim[1], 1.0])
        candidate = pose(rotation, ray * distance - rotation @ centre)
        if not renderer.in_front(candidate):
            continue
        points = renderer.project(candidate)
        inside = (
            (points[:, 0] >= 8)
            & (points[:, 1] >= 8)
            & (points[:, 0] <= width - 9)
            & (points[:, 1] <= height - 9)
        )
        if inside.mean() >= MIN_VISIBLE_FRACTION:
            poses.append(candidate)
    return poses


def hand_eye_poses(
    renderer: BoardRenderer,
    count: int,
    rng: np.random.Generator,
    turn_deg: tuple[float, float] = (10.0, 35.0),
    distance_m: tuple[float, float] = (0.30, 0.42),
    offset_m: float = 0.03,
    max_attempts: int = 10_000,
) -> list[np.ndarray]:
    """``count`` ``camera_T_board`` poses for a hand-eye calibration, whole board in
    view.

    Each turns the board by an angle drawn in ``turn_deg`` about a random 3-D axis
    (so the relative rotations between poses have varied axes), with its centre at a
    depth drawn in ``distance_m`` and up to ``offset_m`` off the optical axis; a draw
    is kept when every corner is at least 5 px inside the image.

    Raises:
        CalibrationError: No acceptable pose in ``max_attempts`` draws.
    """
    width, height = renderer.size
    centre = np.array([renderer.board.size_m[0] / 2, renderer.board.size_m[1] / 2, 0.0])
    poses: list[np.ndarray] = []
    for _ in range(max_attempts):
        if len(poses) == count:
            return poses
        axis = rng.normal(size=3)
        turn = Rotation.from_rotvec(
            axis / np.linalg.norm(axis) * np.deg2rad(rng.uniform(*turn_deg))
        )
        rotation = turn.as_matrix()
        ahead = np.array(
            [
                rng.uniform(-offset_m, offset_m),
                rng.uniform(-offset_m, offset_m),
                rng.uniform(*distance_m),
            ]
        )
        candidate = pose(rotation, ahead - rotation @ centre)
        if not renderer.in_front(candidate):
            continue
        points = renderer.project(candidate)
        if (
            points.min() >= 5
            and points[:, 0].max() <= width - 6
            and points[:, 1].max() <= height - 6
        ):
            poses.append(candidate)
    if len(poses) == count:
        return poses
    raise CalibrationError(
        f"no acceptable hand-eye pose in {max_attempts} draws: the board does not fit "
        f"the image at {distance_m} m"
    )
