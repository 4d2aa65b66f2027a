r"""Straight-line features of a square marker: its four sides as image lines
:math:`(\rho, \theta)` (Espiau, Chaumette & Rives 1992; ViSP's ``vpFeatureLine``).

A side's image line is :math:`x \cos\theta + y \sin\theta = \rho` in normalised
coordinates :math:`x = (u - c_x)/f`, :math:`y = (v - c_y)/f`. Each side runs from one
corner to the next in :data:`~.geometry.CORNER_NAMES` order (top, right, bottom,
left as printed); its normal :math:`(\cos\theta, \sin\theta)` is its direction turned
by +90 degrees in the image (x right, y down), which points into the marker, so every
:math:`\rho` of a marker around the image centre is negative and :math:`\theta` is
fixed by the side's direction, not only by the line. At the desired pose (marker
upright, centred, at :math:`Z^*`) :math:`\theta^* = (\pi/2, \pi, -\pi/2, 0)` and
:math:`\rho^* = -f a / Z^*` in pixels, :math:`a` the half side. A measured
:math:`\theta` is taken near :math:`\theta^*` plus the marker's roll, the same for
the four sides (:func:`unwrapped_angles`), so that the error does not jump by
:math:`2\pi` and the sides agree on which way to turn.

Features: :math:`s = (\rho_1, \theta_1, \ldots, \rho_4, \theta_4)`, :math:`\rho` in
pixels (:math:`f\rho`), :math:`\theta` in rad. The 3-D side lies in the marker plane
:math:`A X + B Y + C Z + D = 0` (optical frame: :math:`(A, B, C) = {}^cR_o e_z`, the
marker's normal, :math:`D = -(A, B, C) \cdot {}^ct_o`). With
:math:`\lambda_\rho = (A \rho \cos\theta + B \rho \sin\theta + C)/D` and
:math:`\lambda_\theta = (A \sin\theta - B \cos\theta)/D` (:math:`\rho` normalised),
for a camera twist :math:`(v, \omega)`:

.. math::

    L_\rho = \big[\lambda_\rho c,\ \lambda_\rho s,\ -\lambda_\rho \rho,\
        (1 + \rho^2) s,\ -(1 + \rho^2) c,\ 0\big], \qquad
    L_\theta = \big[\lambda_\theta c,\ \lambda_\theta s,\ -\lambda_\theta \rho,\
        -\rho c,\ -\rho s,\ -1\big]

(:math:`c = \cos\theta`, :math:`s = \sin\theta`; the pixel row of :math:`\rho` is f
times :math:`L_\rho`). They follow from a point of the line,
:math:`(x, y) = \rho (c, s) + l (-s, c)`, whose image motion (the point matrix) keeps
it on the moving line for every :math:`l`: the part of
:math:`\dot x c + \dot y s` constant in :math:`l` is :math:`\dot\rho`, the part in
:math:`l` is :math:`-\dot\theta`; the depth enters through the plane,
:math:`1/Z = -(A x + B y + C)/D`. The plane is the pose that fits the four corners
(the intersections of consecutive sides, :func:`~.pose.estimate_marker_pose`), its
distance scaled to the depth given, as the ``points`` descriptor's corner depths are;
``tests/test_marker_lines.py`` checks :math:`L` against finite differences.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...camera import CameraIntrinsics
from ...exceptions import GeometryError
from .base_descriptor import MarkerDescriptor
from .pose import estimate_marker_pose

#: The sides, each from corner i to corner i + 1 (mod 4).
SIDE_NAMES: tuple[str, ...] = ("top", "right", "bottom", "left")
#: The sides' angles theta* at the desired pose (rad).
DESIRED_THETA = np.array([0.5 * np.pi, np.pi, -0.5 * np.pi, 0.0])


def _wrap(angle: np.ndarray | float) -> np.ndarray | float:
    """An angle (rad) in [-pi, pi)."""
    return np.mod(np.asarray(angle) + np.pi, 2.0 * np.pi) - np.pi


def unwrapped_angles(theta: np.ndarray) -> np.ndarray:
    r"""The sides' angles (4,) taken near :math:`\theta^* + \bar r`, with :math:`\bar r`
    the circular mean of :math:`\theta - \theta^*` (the marker's roll in the image):
    :math:`\theta_i^* + \bar r + \mathrm{wrap}(\theta_i - \theta_i^* - \bar r)`. Every
    side's error then says the same roll, also past a quarter turn, where taking each
    side near its own :math:`\theta^*` alone would split them between :math:`\pm\pi`
    and their commands would cancel."""
    offset = np.asarray(theta, dtype=float) - DESIRED_THETA
    roll = float(np.arctan2(np.mean(np.sin(offset)), np.mean(np.cos(offset))))
    return DESIRED_THETA + roll + _wrap(offset - roll)


def corner_lines(corners: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
    r"""The four sides' :math:`(\rho, \theta)` (4, 2) of corners (4, 2) px: :math:`\rho`
    in pixels from the principal point, :math:`\theta` in :math:`(-\pi, \pi]` (module
    docstring)."""
    p = np.asarray(corners, dtype=float).reshape(4, 2) - (intrinsics.cx, intrinsics.cy)
    d = np.roll(p, -1, axis=0) - p
    theta = np.arctan2(d[:, 0], -d[:, 1])  # The normal (-d_y, d_x).
    rho = p[:, 0] * np.cos(theta) + p[:, 1] * np.sin(theta)
    return np.column_stack([rho, theta])


def line_corners(lines: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
    """The corners (4, 2) px where consecutive sides (4, 2) ``(rho px, theta)`` meet:
    corner i is on side i - 1 and side i.

    Raises:
        GeometryError: Two consecutive sides are parallel in the image.
    """
    lines = np.asarray(lines, dtype=float).reshape(4, 2)
    corners = np.empty((4, 2))
    for i in range(4):
        (rho_a, th_a), (rho_b, th_b) = lines[i - 1], lines[i]
        normals = np.array([[np.cos(th_a), np.sin(th_a)], [np.cos(th_b), np.sin(th_b)]])
        det = float(np.linalg.det(normals))
        if abs(det) < 1e-9:
            raise GeometryError("two consecutive marker sides are parallel in the image")
        corners[i] = np.linalg.solve(normals, [rho_a, rho_b])
    return corners + (intrinsics.cx, intrinsics.cy)


def line_interaction_matrix(
    rho: float, theta: float, plane: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    r"""The rows :math:`L_\rho, L_\theta` (6,) of a line, :math:`\rho` normalised, in the
    plane ``plane`` = (A, B, C, D) of the optical frame (module docstring)."""
    a, b, c3, d = plane
    c, s = np.cos(theta), np.sin(theta)
    lam_rho = (a * rho * c + b * rho * s + c3) / d
    lam_theta = (a * s - b * c) / d
    r2 = 1.0 + rho * rho
    l_rho = np.array([lam_rho * c, lam_rho * s, -lam_rho * rho, r2 * s, -r2 * c, 0.0])
    l_theta = np.array([lam_theta * c, lam_theta * s, -lam_theta * rho, -rho * c, -rho * s, -1.0])
    return l_rho, l_theta


@dataclass(frozen=True)
class MarkerLinesDescriptor(MarkerDescriptor):
    r"""IBVS on the marker's four sides as lines: :math:`s = (\rho_i, \theta_i)`,
    8 features, :math:`\rho` px and :math:`\theta` rad (module docstring). The depth is
    the marker centre's (m); the plane of :meth:`interaction_matrix` comes from the
    pose of the corners the lines meet at."""

    name: str = "lines"

    @property
    def feature_names(self) -> tuple[str, ...]:
        return tuple(f"{side}.{part}" for side in SIDE_NAMES for part in ("rho", "theta"))

    @property
    def feature_units(self) -> tuple[str, ...]:
        return ("px", "rad") * 4

    def _lines(self, corners: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
        lines = corner_lines(corners, intrinsics)
        lines[:, 1] = unwrapped_angles(lines[:, 1])
        return lines.ravel()

    def _measure(self, detection, intrinsics: CameraIntrinsics) -> tuple[np.ndarray, float]:
        _, translation = self.pose(detection, intrinsics)
        return self._lines(detection.corners, intrinsics), float(translation[2])

    def desired(self, intrinsics: CameraIntrinsics) -> np.ndarray:
        return self._lines(self.desired_corners(intrinsics), intrinsics)

    def interaction_matrix(
        self, s: np.ndarray, depth: float, intrinsics: CameraIntrinsics
    ) -> np.ndarray:
        lines = np.asarray(s, dtype=float).reshape(4, 2)
        corners = line_corners(lines, intrinsics)
        rotation, translation = estimate_marker_pose(corners, self.marker_size, intrinsics)
        normal = rotation[:, 2]
        plane = np.append(normal, -float(normal @ translation) * float(depth) / translation[2])
        f = intrinsics.f
        lmat = np.empty((8, 6))
        for i, (rho_px, theta) in enumerate(lines):
            l_rho, l_theta = line_interaction_matrix(rho_px / f, theta, plane)
            lmat[2 * i] = f * l_rho
            lmat[2 * i + 1] = l_theta
        return lmat

    def image_points(self, s: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
        return line_corners(np.asarray(s, dtype=float).reshape(4, 2), intrinsics)

    def pixel_scale(self, intrinsics: CameraIntrinsics) -> np.ndarray:
        r"""Pixels per unit: 1 for :math:`\rho`; for :math:`\theta` the half side's image
        at the goal, :math:`f a / Z^*` px per rad (a side turning by :math:`d\theta`
        about its middle moves its ends by that much)."""
        half_side_px = intrinsics.f * 0.5 * self.marker_size / self.desired_depth
        return np.tile([1.0, half_side_px], 4)
