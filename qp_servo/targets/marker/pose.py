r"""The marker's pose from its four image corners, and the rotation features' maths.

- :func:`estimate_marker_pose`: ``cv2.solvePnP(..., SOLVEPNP_IPPE_SQUARE)`` converted to
  the marker frame of :mod:`.geometry`, then :func:`refine_marker_pose` (Gauss-Newton on
  the reprojection error, keeping the rotation a matrix);
- :func:`theta_u_interaction`: :math:`L_{\theta u}` of the angle-axis of
  :math:`{}^{c^*} R_c` (the derivation is in :mod:`.descriptors`);
- :func:`rotation_exp`, :func:`rotation_log`: SO(3)'s exponential and logarithm
  (``scipy.spatial.transform.Rotation``);
- :func:`diagonal_intersection`: the exact image of the marker's centre.
"""

from __future__ import annotations

import functools
import math

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from ...camera import CameraIntrinsics
from ...exceptions import GeometryError
from ..points import skew
from .geometry import marker_corners

#: Marker frame (x right, y down, z into the marker) to OpenCV's IPPE_SQUARE object
#: frame (x right, y up, z out of the marker): P_cv = D P_o.
_OPENCV_FROM_MARKER = np.diag([1.0, -1.0, -1.0])


#: Below this angle (rad) the coefficient of [theta u]_x^2 in L_theta_u is a series.
_SMALL_ANGLE = 1e-2


def rotation_exp(theta_u: np.ndarray) -> np.ndarray:
    r"""The rotation matrix :math:`\exp([\theta u]_\times)` of an angle-axis (rad)."""
    return Rotation.from_rotvec(np.asarray(theta_u, dtype=float)).as_matrix()


def rotation_log(rotation: np.ndarray) -> np.ndarray:
    r"""The angle-axis :math:`\theta u` (rad, :math:`\theta \in [0, \pi]`) of a rotation
    matrix. SciPy goes through the unit quaternion, so it is accurate near
    :math:`\theta = 0` and near :math:`\pi` (where the trace formula is not); at
    :math:`\theta = \pi` the sign of :math:`u` is arbitrary (both are the same rotation)."""
    return Rotation.from_matrix(np.asarray(rotation, dtype=float)).as_rotvec()


def theta_u_interaction(theta_u: np.ndarray) -> np.ndarray:
    r""":math:`L_{\theta u}` (3 x 3, dimensionless) with
    :math:`\tfrac{d}{dt}(\theta u) = L_{\theta u} \omega` for :math:`\theta u` the
    angle-axis of :math:`{}^{c^*} R_c` and :math:`\omega` the camera's angular velocity
    in its own optical frame:

    .. math::

        L_{\theta u} = I + \tfrac12 [\theta u]_\times + c(\theta) [\theta u]_\times^2,
        \quad c(\theta) = \frac{1 - (\theta/2)\cot(\theta/2)}{\theta^2}
        = \frac{1}{\theta^2}\Big(1 - \frac{\operatorname{sinc}\theta}
          {\operatorname{sinc}^2(\theta/2)}\Big),

    with :math:`c = 1/12 + \theta^2/720 + \theta^4/30240 + O(\theta^6)` near 0 and
    :math:`c(\pi) = 1/\pi^2`.
    """
    w = np.asarray(theta_u, dtype=float)
    theta = float(np.linalg.norm(w))
    if theta < _SMALL_ANGLE:
        t2 = theta * theta
        c = 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
    else:
        half = 0.5 * theta
        c = (1.0 - half * np.cos(half) / np.sin(half)) / theta**2
    wx = skew(w)
    return np.eye(3) + 0.5 * wx + c * wx @ wx


def estimate_marker_pose(
    corners: np.ndarray, marker_size: float, intrinsics: CameraIntrinsics
) -> tuple[np.ndarray, np.ndarray]:
    r"""The marker's pose in the optical frame from its four image corners.

    ``cv2.solvePnP(..., flags=cv2.SOLVEPNP_IPPE_SQUARE)``, converted from OpenCV's
    square frame to the marker frame (module docstring), :math:`{}^c R_o = R_{cv} D`,
    then :func:`refine_marker_pose`. IPPE returns NaN (and success) for some corners
    within about :math:`10^{-7}` (m, rad) of the fronto-parallel pose on the optical
    axis, i.e. the desired pose where servoing converges: then ``SOLVEPNP_SQPNP``
    gives the starting pose instead.

    Args:
        corners: Image corners (4, 2) px in :data:`~.geometry.CORNER_NAMES` order.
        marker_size: The marker's side in metres.
        intrinsics: The camera (no distortion).

    Returns:
        ``(R, t)``: :math:`{}^c R_o` (3 x 3) and :math:`{}^c t_o` (3,) in metres, so that
        a marker point :math:`P_o` is at :math:`R P_o + t` in the optical frame.

    Raises:
        GeometryError: If OpenCV finds no pose or the marker is not in front.

    A control step asks for the pose of the same corners several times (the features'
    depth, the ``points`` matrix's corner depths, the recording): the last few
    results are kept, keyed on the corners' values, and copies are returned.
    """
    image = np.ascontiguousarray(np.asarray(corners, dtype=float).reshape(4, 2))
    rotation, translation = _marker_pose(image.tobytes(), float(marker_size), intrinsics)
    return rotation.copy(), translation.copy()


@functools.lru_cache(maxsize=8)
def _marker_pose(
    corner_bytes: bytes, marker_size: float, intrinsics: CameraIntrinsics
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`estimate_marker_pose` of corners given as the bytes of a (4, 2) float
    array (a pure function of its arguments; a raised GeometryError is not kept)."""
    image = np.frombuffer(corner_bytes, dtype=float).reshape(4, 2)
    objects = marker_corners(marker_size) @ _OPENCV_FROM_MARKER
    ok, rvec, tvec = cv2.solvePnP(
        objects, image, intrinsics.matrix, None, flags=cv2.SOLVEPNP_IPPE_SQUARE
    )
    if not (ok and np.all(np.isfinite(rvec)) and np.all(np.isfinite(tvec))):
        # IPPE returns NaN, reporting success, within ~1e-7 of the fronto-parallel
        # pose on the axis: the desired pose, where a servo converges.
        ok, rvec, tvec = cv2.solvePnP(
            objects, image, intrinsics.matrix, None, flags=cv2.SOLVEPNP_SQPNP
        )
    if not (ok and np.all(np.isfinite(rvec)) and np.all(np.isfinite(tvec))):
        raise GeometryError("solvePnP found no marker pose")
    rotation = rotation_exp(rvec.ravel()) @ _OPENCV_FROM_MARKER
    translation = tvec.ravel().astype(float)
    if not translation[2] > 0.0:
        raise GeometryError("the marker pose is not in front of the camera")
    return refine_marker_pose(rotation, translation, image, marker_size, intrinsics)


def refine_marker_pose(
    rotation: np.ndarray,
    translation: np.ndarray,
    corners: np.ndarray,
    marker_size: float,
    intrinsics: CameraIntrinsics,
    iterations: int = 5,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Gauss-Newton on the corners' reprojection error (px), with our marker frame.

    The update :math:`(\delta\omega, \delta t)` moves the marker in the optical frame,
    :math:`R \leftarrow \exp([\delta\omega]_\times) R`, :math:`t \leftarrow t + \delta t`;
    a corner :math:`P = R P_o + t` then moves by :math:`-[R P_o]_\times \delta\omega +
    \delta t` and its pixel by :math:`\tfrac{f}{Z}\begin{bmatrix}1 & 0 & -x \\ 0 & 1 &
    -y\end{bmatrix}` of that. Why not OpenCV's refiners: they work on its rotation
    vector, which for a marker facing the camera is near a half turn, where the
    matrix-to-vector conversion loses up to :math:`10^{-8}` rad (IPPE's own output
    carries that error); here the rotation stays a matrix and each update is small, so
    nothing is lost, and exact corners give the pose to machine precision. Stops when a
    step is below :math:`10^{-15}`.

    Raises:
        GeometryError: If the corners are not all in front of the camera (depth > 0)
            at the start, on the way or at the fit's end.
    """
    rotation = np.asarray(rotation, dtype=float)
    translation = np.asarray(translation, dtype=float).copy()
    image = np.asarray(corners, dtype=float).reshape(4, 2)
    objects = marker_corners(marker_size)
    f = intrinsics.f
    jacobian = np.empty((8, 6))
    for _ in range(iterations):
        rotated = objects @ rotation.T
        points = rotated + translation
        z = points[:, 2]
        if np.any(z <= 0.0):
            raise GeometryError("the marker pose is not in front of the camera")
        x, y = points[:, 0] / z, points[:, 1] / z
        residual = np.column_stack([f * x + intrinsics.cx, f * y + intrinsics.cy]) - image
        _corner_jacobian(rotated, points, f, jacobian)
        step = np.linalg.lstsq(jacobian, -residual.ravel(), rcond=None)[0]
        rotation = rotation_exp(step[:3]) @ rotation
        translation += step[3:]
        if np.linalg.norm(step) < 1e-15:
            break
    # The last step is checked too: on corners no marker in front could give (1e7 px of
    # noise), Gauss-Newton can step the marker behind the camera.
    if not np.all((objects @ rotation.T + translation)[:, 2] > 0.0):
        raise GeometryError("the marker pose is not in front of the camera")
    return rotation, translation


def _corner_jacobian(rotated: np.ndarray, points: np.ndarray, f: float, out: np.ndarray) -> None:
    r"""The corners' pixel motion (8 x 6) under :math:`(\delta\omega, \delta t)` of the
    marker in the optical frame (:func:`refine_marker_pose`), into ``out``:
    ``rotated`` the corners :math:`R P_o` (4, 3), ``points`` :math:`R P_o + t`, m."""
    z = points[:, 2]
    x, y = points[:, 0] / z, points[:, 1] / z
    for i in range(4):
        d_pixel = (f / z[i]) * np.array([[1.0, 0.0, -x[i]], [0.0, 1.0, -y[i]]])
        out[2 * i : 2 * i + 2, :3] = -d_pixel @ skew(rotated[i])
        out[2 * i : 2 * i + 2, 3:] = d_pixel


def pose_covariance(
    rotation: np.ndarray,
    translation: np.ndarray,
    marker_size: float,
    intrinsics: CameraIntrinsics,
    pixel_noise_px: float,
) -> np.ndarray:
    r"""Covariance (6 x 6) of the pose that :func:`estimate_marker_pose` fits to corners
    with independent noise of :math:`\sigma` px per coordinate, at the pose
    :math:`({}^cR_o, {}^ct_o)`: to first order :math:`\Sigma = \sigma^2 (J^T J)^{-1}`,
    :math:`J` the corners' motion (8 x 6) under the marker's small rotation
    :math:`\delta\theta` (rad, :math:`R \leftarrow \exp([\delta\theta]_\times) R`,
    optical frame) and translation :math:`\delta t` (m), in that order.

    It says how little four corners tell of a tilt: near the fronto-parallel pose a
    tilt :math:`\theta` about an image axis moves each corner by about
    :math:`f a^2 \theta / Z^2` px (:math:`a` the half side), 1.6 px per rad for a
    0.1 m marker at 0.8 m with f = 416 px, so :math:`\sigma` = 0.02 px of corner noise is
    about 6 mrad of tilt, while the centre's image is known to :math:`\sigma`.
    """
    rotated = marker_corners(marker_size) @ np.asarray(rotation, dtype=float).T
    points = rotated + np.asarray(translation, dtype=float)
    if np.any(points[:, 2] <= 0.0):
        raise GeometryError("the marker pose is not in front of the camera")
    jacobian = np.empty((8, 6))
    _corner_jacobian(rotated, points, intrinsics.f, jacobian)
    return float(pixel_noise_px) ** 2 * np.linalg.inv(jacobian.T @ jacobian)


def diagonal_intersection(corners: np.ndarray) -> np.ndarray:
    r"""The image (px) of the marker centre: the intersection of the imaged diagonals
    (top-left to bottom-right, top-right to bottom-left). Projection keeps incidence,
    so this is exact, unlike the corners' mean (:attr:`MarkerDetection.center`).

    Raises:
        GeometryError: If the diagonals are parallel (a degenerate quadrilateral).
    """
    (u0, v0), (u1, v1), (u2, v2), (u3, v3) = np.asarray(corners, dtype=float).reshape(4, 2).tolist()
    # The lines through (u, v, 1) points and their meet, as cross products written out
    # on plain floats (np.cross's own operations, in its order: the same bits, at a
    # tenth of its set-up): a = p0 x p2, b = p1 x p3, centre = a x b.
    a = (v0 - v2, u2 - u0, u0 * v2 - v0 * u2)
    b = (v1 - v3, u3 - u1, u1 * v3 - v1 * u3)
    centre = (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    largest = max(abs(u0), abs(v0), abs(u1), abs(v1), abs(u2), abs(v2), abs(u3), abs(v3))
    scale = largest * math.hypot(u0 - u2, v0 - v2) * math.hypot(u1 - u3, v1 - v3)
    if abs(centre[2]) <= 1e-12 * scale:
        raise GeometryError("the marker's image diagonals do not intersect")
    return np.array([centre[0] / centre[2], centre[1] / centre[2]])
