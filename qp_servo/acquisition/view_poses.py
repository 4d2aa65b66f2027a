r"""Board poses for a calibration's views: varied, tilted, the board in view.

:func:`propose_view` draws one ``camera_T_board`` (board frame to optical frame, m)
from the distribution of :func:`qp_servo.calibration.synthetic.calibration_poses`
(the bench the accuracy figures of :mod:`qp_servo.calibration` come from), closer: the
board's centre aimed at cell ``aim`` of a 3 x 3 grid over the image (20, 50, 80 % of
its width and height, jittered by 15 px), the board tilted by an angle in
``tilt_deg`` about a random axis of the image plane, rolled by up to ``roll_deg``
about the optical axis, at the distance where the untilted board spans a fraction
in ``fill`` of the image width (:data:`FILL`: filling the frame, which a wide lens
needs). Corners reaching the image's edges fix the
distortion; the tilt fixes the focal length; the tilts about varied axes give the
rotations about varied axes a hand-eye calibration needs.

:func:`visible_fraction` is the share of the board's corners the camera sees
(through its lens) at least :data:`EDGE_MARGIN_PX` inside the image.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from ..calibration.board import CalibrationBoard
from ..lens import Lens

#: Corners closer than this to the image's edge (px) do not count as seen.
EDGE_MARGIN_PX = 8.0
#: Nearest depth (m) of the board's corners in front of the camera.
MIN_DEPTH_M = 0.05
#: The untilted board's width over the image width: the board fills the frame and
#: more, so the corners reach the image's edges in every view. On the FR3's camera
#: (fovy 60 deg, k1 = -0.25) over 18 seeds of 20 views, (0.8, 1.3) leaves the
#: undistortion of the central 80 % at 0.130 px (median; worst 0.267) where the
#: synthetic bench's (0.6, 1.05) leaves 0.18 px (worst 0.31, 10 seeds).
FILL = (0.8, 1.3)
#: Share of the corners a view must show (a board larger than the frame shows ~60 %).
MIN_VISIBLE_FRACTION = 0.45
#: The 3 x 3 grid the views aim at, as fractions of the image width and height.
AIM_FRACTIONS = (0.2, 0.5, 0.8)


@dataclass(frozen=True)
class ViewDistribution:
    """The distribution :func:`propose_view` draws from (module docstring).

    Attributes:
        tilt_deg: Range of the board's tilt, deg.
        roll_deg: Largest roll about the optical axis, deg.
        fill: Range of the untilted board's width over the image width.
        aims: Fractions of the image width and height of the 3 x 3 aiming grid.
        min_visible: Share of the board's corners a view must show.
    """

    tilt_deg: tuple[float, float] = (20.0, 50.0)
    roll_deg: float = 23.0
    fill: tuple[float, float] = FILL
    aims: tuple[float, float, float] = AIM_FRACTIONS
    min_visible: float = MIN_VISIBLE_FRACTION


def propose_view(
    lens: Lens,
    board: CalibrationBoard,
    aim: int,
    rng: np.random.Generator,
    distribution: ViewDistribution | None = None,
) -> np.ndarray:
    """One ``camera_T_board`` (4x4, m) aimed at grid cell ``aim mod 9`` (module
    docstring)."""
    d = ViewDistribution() if distribution is None else distribution
    cells = [(fx, fy) for fy in d.aims for fx in d.aims]
    fx, fy = cells[aim % len(cells)]
    target = np.array([fx * lens.width, fy * lens.height]) + rng.normal(0.0, 15.0, 2)
    axis = rng.normal(size=2)
    axis /= np.linalg.norm(axis)
    tilt = Rotation.from_rotvec(np.deg2rad(rng.uniform(*d.tilt_deg)) * np.array([*axis, 0.0]))
    roll = Rotation.from_rotvec([0.0, 0.0, np.deg2rad(rng.uniform(-d.roll_deg, d.roll_deg))])
    rotation = (tilt * roll).as_matrix()
    board_w, board_h = board.size_m
    distance = lens.pinhole.f * board_w / (rng.uniform(*d.fill) * lens.width)
    ray = np.append(lens.normalized(target), 1.0)
    camera_T_board = np.eye(4)
    camera_T_board[:3, :3] = rotation
    camera_T_board[:3, 3] = ray * distance - rotation @ [board_w / 2, board_h / 2, 0.0]
    return camera_T_board


def visible_fraction(lens: Lens, board: CalibrationBoard, camera_T_board: np.ndarray) -> float:
    """The share of the board's corners seen at least :data:`EDGE_MARGIN_PX` inside the
    image through ``lens``; 0 when a corner is nearer than :data:`MIN_DEPTH_M` (the
    board crosses the camera's plane)."""
    corners = board.corner_points()
    in_camera = corners @ camera_T_board[:3, :3].T + camera_T_board[:3, 3]
    if np.min(in_camera[:, 2]) < MIN_DEPTH_M:
        return 0.0
    pixels, _ = cv2.projectPoints(
        in_camera.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), lens.K, np.array(lens.distortion)
    )
    pixels = pixels.reshape(-1, 2)
    # A polynomial lens turns back far outside its image: rays beyond the image
    # corners' would project inside again.
    image_corners = [[0, 0], [lens.width, 0], [0, lens.height], [lens.width, lens.height]]
    reach = np.max(np.linalg.norm(lens.normalized(np.array(image_corners, float)), axis=1))
    radius = np.linalg.norm(in_camera[:, :2] / in_camera[:, 2:], axis=1)
    m = EDGE_MARGIN_PX
    inside = (
        (radius <= reach)
        & (pixels[:, 0] >= m)
        & (pixels[:, 1] >= m)
        & (pixels[:, 0] <= lens.width - m)
        & (pixels[:, 1] <= lens.height - m)
    )
    return float(inside.mean())
