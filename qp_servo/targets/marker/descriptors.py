r"""Feature descriptors of a square marker (Chaumette & Hutchinson 2006, "Visual servo
control, Part I"; Malis, Chaumette & Boudet 1999) and their interaction matrices.

Each descriptor turns a :class:`~.detection.MarkerDetection` (four corners in
pixels, in :data:`~.geometry.CORNER_NAMES` order) into a feature vector
:math:`s`, gives the desired vector :math:`s^*` and the interaction matrix :math:`L`
with :math:`\dot s = L \xi` for a static marker, :math:`\xi = (v, \omega)` the camera
twist in the optical frame (m/s, rad/s). They offer the interface of
:class:`qp_servo.targets.base.FeatureDescriptor` (duck-typed), so every law takes them.

Frames and the desired pose. The marker frame :math:`o` is that of
:mod:`.geometry` (origin at the centre, x right, y down as printed, z into the
marker). The pose of the marker in the current camera frame :math:`c` is
:math:`({}^c R_o, {}^c t_o)`: a marker point :math:`P_o` is at
:math:`P_c = {}^c R_o P_o + {}^c t_o` (m). The desired camera :math:`c^*` faces the
marker upright with its centre on the optical axis at the desired depth :math:`Z^*`:
:math:`{}^{c^*} R_o = I`, :math:`{}^{c^*} t_o = (0, 0, Z^*)`. Hence the rotation from
the current to the desired camera is :math:`{}^{c^*} R_c = {}^c R_o^T`, and every
corner is at depth :math:`Z^*` at the desired pose.

Pose estimate (:func:`estimate_marker_pose`): ``cv2.solvePnP`` with
``SOLVEPNP_IPPE_SQUARE`` on the four corners, then a Gauss-Newton on the reprojection
error in our frame (:func:`refine_marker_pose`). IPPE_SQUARE imposes its own object frame and
point order: :math:`(-a, a, 0), (a, a, 0), (a, -a, 0), (-a, -a, 0)`, y up and z out of
the marker towards the camera. In our frame those are top-left, top-right,
bottom-right, bottom-left, i.e. our order, with :math:`P_{cv} = D P_o`,
:math:`D = \operatorname{diag}(1, -1, -1)`; so :math:`{}^c R_o = R_{cv} D` and the
translations are equal. For a marker facing the camera :math:`R_{cv}` is near a half
turn, where OpenCV's matrix-to-vector conversion inside IPPE loses up to
:math:`10^{-8}` rad; the refinement (:func:`refine_marker_pose`) restores machine
precision.

Rotation features. :math:`\theta u` is the angle-axis of :math:`{}^{c^*} R_c`
(:math:`\theta \in [0, \pi]`, rad). As the camera turns at :math:`\omega`,
:math:`{}^{c^*} \dot R_c = {}^{c^*} R_c [\omega]_\times`, so
:math:`\tfrac{d}{dt}(\theta u) = L_{\theta u} \omega` with

.. math::

    L_{\theta u} = I + \tfrac{\theta}{2} [u]_\times
      + \Big(1 - \frac{\operatorname{sinc}\theta}{\operatorname{sinc}^2(\theta/2)}\Big)
        [u]_\times^2, \qquad \operatorname{sinc} x = \frac{\sin x}{x}

(the inverse right Jacobian of SO(3)). Chaumette & Hutchinson print
:math:`-\tfrac{\theta}{2}[u]_\times`: that is the left-Jacobian form, the one of a
rotation that the camera's motion multiplies on the left; for the inverse rotation
:math:`{}^{c} R_{c^*}`, with :math:`\theta u' = -\theta u`,
:math:`\tfrac{d}{dt}\theta u' = -(I - \tfrac{\theta}{2}[u']_\times + \ldots)\omega`.
For our :math:`\theta u` of :math:`{}^{c^*} R_c` and :math:`\omega` in the current
optical frame, the finite-difference tests (``tests/test_marker_features.py``) confirm
the plus sign. The sign does not change a law's rotation command: :math:`u` spans the
kernel of both skew terms, so :math:`L_{\theta u}^{-1} \theta u = \theta u`. Numerically,
:math:`\operatorname{sinc}\theta / \operatorname{sinc}^2(\theta/2) =
(\theta/2)\cot(\theta/2)`, evaluated on :math:`[\theta u]_\times` with a series near
:math:`\theta = 0`; it is finite up to :math:`\theta = \pi` (the angle-axis is
computed through a unit quaternion, safe near 0 and near :math:`\pi`).

Descriptors:

- ``points`` (:class:`MarkerPointsDescriptor`, 8): the corners in pixels,
  :math:`(u_1, v_1, \ldots, u_4, v_4)`, each with the point matrix
  :func:`~qp_servo.targets.points.point_interaction_matrix`.
- ``pose`` (:class:`MarkerPoseDescriptor`, 6, PBVS): :math:`s = ({}^c t_o, \theta u)`.
- ``pose-camera`` (:class:`MarkerCameraPoseDescriptor`, 6, the textbook PBVS):
  :math:`s = ({}^{c^*} t_c, \theta u)`.
- ``2.5d`` (:class:`Marker25DDescriptor`, 6): :math:`s = (u, v, \log Z, \theta u)` of
  the marker centre.
- ``lines`` (:class:`~.lines.MarkerLinesDescriptor`, 8): the four sides as image lines
  :math:`(\rho, \theta)` (:mod:`.lines`).

For all of them, the pixel error of the MAE metric (:meth:`pixel_error`) is that of the
four corners against their desired image, and the visibility points are the four
corners.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...camera import CameraIntrinsics
from ...exceptions import InvalidDescriptor, hint
from ..base import DESIRED_DEPTH_M
from ..points import point_interaction_matrix, skew
from .base_descriptor import MarkerDescriptor
from .geometry import CORNER_NAMES, marker_corners
from .lines import MarkerLinesDescriptor
from .pose import (
    diagonal_intersection,
    estimate_marker_pose,
    rotation_exp,
    rotation_log,
    theta_u_interaction,
)

#: Names accepted by :func:`make_marker_descriptor`.
MARKER_DESCRIPTOR_NAMES = ("points", "pose", "pose-camera", "2.5d", "lines")
#: Depth choices of the ``points`` descriptor (ViSP's current / desired / mean).
DEPTH_FROM_CHOICES = ("pose", "desired", "mean")


@dataclass(frozen=True)
class MarkerPointsDescriptor(MarkerDescriptor):
    r"""IBVS on the four corners: :math:`s = (u_1, v_1, \ldots, u_4, v_4)` px, each
    corner with the point matrix :math:`L_p(u_i, v_i, Z_i)` (px/s per m/s, rad/s).

    ``depth_from`` (ViSP's choices) sets the corner depths :math:`Z_i` (m) in
    :meth:`interaction_matrix` ``(s, depth)``:

    - ``pose``: :math:`Z_i = Z \rho_i`, where :math:`Z` is the ``depth`` given (the
      centre's, as :meth:`measure` returns it) and :math:`\rho_i = Z_i / Z_c` the
      depth ratios of the pose that fits the corners of ``s``
      (:func:`estimate_marker_pose`). With the measured depth this is the exact
      :math:`L` of the current image.
    - ``desired``: :math:`Z_i = Z^*` for all, the corners' depth at the desired pose:
      :math:`L = L_p(s, Z^*)`; ``depth`` is ignored.
    - ``mean``: ViSP's :math:`L = (L(s, Z_i) + L^*)/2`, the mean of the ``pose`` matrix
      and the desired one :math:`L^* = L_p(s^*, Z^*)`.

    With a law's ``interaction`` setting: ``current`` calls
    :meth:`interaction_matrix` with the measured s and depth, so it gives the matrix
    above (``current`` + ``mean`` is ViSP's mean); ``desired`` calls it once with
    :math:`(s^*, Z^*)`, where all three choices give :math:`L^*`: ``desired`` always
    means :math:`L^*` whatever ``depth_from``.

    Attributes:
        depth_from: ``pose``, ``desired`` or ``mean``.
    """

    name: str = "points"
    depth_from: str = "pose"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.depth_from not in DEPTH_FROM_CHOICES:
            raise InvalidDescriptor(
                f"depth_from must be one of {', '.join(DEPTH_FROM_CHOICES)},"
                f" got {self.depth_from!r}" + hint(str(self.depth_from), DEPTH_FROM_CHOICES)
            )

    @property
    def feature_names(self) -> tuple[str, ...]:
        return tuple(f"{corner}.{axis}" for corner in CORNER_NAMES for axis in ("u", "v"))

    def _measure(self, detection, intrinsics: CameraIntrinsics) -> tuple[np.ndarray, float]:
        _, translation = self.pose(detection, intrinsics)
        s = np.asarray(detection.corners, dtype=float).reshape(4, 2).ravel().copy()
        return s, float(translation[2])

    def desired(self, intrinsics: CameraIntrinsics) -> np.ndarray:
        return self.desired_corners(intrinsics).ravel()

    def corner_depths(self, s: np.ndarray, depth: float, intrinsics: CameraIntrinsics):
        r"""The corners' depths :math:`Z \rho_i` (4,) m of the ``pose`` choice."""
        corners = np.asarray(s, dtype=float).reshape(4, 2)
        rotation, translation = estimate_marker_pose(corners, self.marker_size, intrinsics)
        z = (marker_corners(self.marker_size) @ rotation.T + translation)[:, 2]
        return float(depth) * z / translation[2]

    def interaction_matrix(
        self, s: np.ndarray, depth: float, intrinsics: CameraIntrinsics
    ) -> np.ndarray:
        uv = np.asarray(s, dtype=float).reshape(4, 2)
        if self.depth_from == "desired":
            return point_interaction_matrix(uv, self.desired_depth, intrinsics)
        current = point_interaction_matrix(uv, self.corner_depths(s, depth, intrinsics), intrinsics)
        if self.depth_from == "pose":
            return current
        desired = point_interaction_matrix(
            self.desired_corners(intrinsics), self.desired_depth, intrinsics
        )
        return 0.5 * (current + desired)

    def image_points(self, s: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
        return np.asarray(s, dtype=float).reshape(4, 2)

    def pixel_scale(self, intrinsics: CameraIntrinsics) -> np.ndarray:
        return np.ones(self.size)


@dataclass(frozen=True)
class MarkerPoseDescriptor(MarkerDescriptor):
    r"""PBVS, Chaumette & Hutchinson's second choice:
    :math:`s = ({}^c t_o, \theta u)`, the marker centre in the optical frame (m) and the
    angle-axis (rad) of :math:`{}^{c^*} R_c`; :math:`s^* = ({}^{c^*} t_o, 0) =
    (0, 0, Z^*, 0, 0, 0)`; for a static marker
    (:math:`\dot P = -v - \omega \times P`)

    .. math::

        L = \begin{bmatrix} -I_3 & [{}^c t_o]_\times \\ 0 & L_{\theta u}\end{bmatrix}.

    Why this choice rather than :math:`s = ({}^{c^*} t_c, \theta u)`: with
    :math:`\dot e = -\lambda e` the marker centre moves on a straight line in the camera
    frame towards :math:`(0, 0, Z^*)`, so its image goes straight to the image centre
    and stays in view, the failure PBVS is known for (Chaumette 1998) being the loss
    of the target; with a camera-frame target the law also suits eye-in-hand tracking
    of a moving marker. The camera's own path is then not a straight line. The
    marker's corners may still leave the image under large tilts: the QP's
    visibility rows keep them in.

    The pose is :func:`estimate_marker_pose`; ``depth`` is :math:`{}^c t_{o,z}`.
    """

    name: str = "pose"
    recovers_pose = True

    @property
    def feature_names(self) -> tuple[str, ...]:
        return ("t.x", "t.y", "t.z", "tu.x", "tu.y", "tu.z")

    @property
    def feature_units(self) -> tuple[str, ...]:
        return ("m", "m", "m", "rad", "rad", "rad")

    @property
    def depth_coordinates(self) -> tuple[int, ...]:
        return (2,)

    def _measure(self, detection, intrinsics: CameraIntrinsics) -> tuple[np.ndarray, float]:
        rotation, translation = self.pose(detection, intrinsics)
        return self.features_of_pose(rotation, translation, intrinsics), float(translation[2])

    def features_of_pose(self, rotation, translation, intrinsics: CameraIntrinsics) -> np.ndarray:
        return np.concatenate([translation, rotation_log(np.asarray(rotation).T)])

    def desired(self, intrinsics: CameraIntrinsics) -> np.ndarray:
        return np.array([0.0, 0.0, self.desired_depth, 0.0, 0.0, 0.0])

    def interaction_matrix(
        self, s: np.ndarray, depth: float, intrinsics: CameraIntrinsics
    ) -> np.ndarray:
        del depth, intrinsics  # L depends on s alone.
        s = np.asarray(s, dtype=float)
        lmat = np.zeros((6, 6))
        lmat[:3] = self._translation_rows(s)
        lmat[3:, 3:] = theta_u_interaction(s[3:])
        return lmat

    def _translation_rows(self, s: np.ndarray) -> np.ndarray:
        """The rows (3, 6) of L for the translation features: :math:`[-I, [{}^c t_o]_\times]`."""
        return np.hstack([-np.eye(3), skew(s[:3])])

    def marker_pose(self, s: np.ndarray, intrinsics: CameraIntrinsics):
        s = np.asarray(s, dtype=float)
        return rotation_exp(s[3:]).T, s[:3]

    def image_points(self, s: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
        return self._corners_of_pose(*self.marker_pose(s, intrinsics), intrinsics)


@dataclass(frozen=True)
class MarkerCameraPoseDescriptor(MarkerPoseDescriptor):
    r"""PBVS, Chaumette & Hutchinson's first choice (the textbook one):
    :math:`s = ({}^{c^*} t_c, \theta u)`, the camera's position in the desired camera
    frame (m) and the angle-axis (rad) of :math:`{}^{c^*} R_c`; :math:`s^* = 0`. With
    :math:`{}^{c^*} R_o = I` and :math:`{}^{c^*} t_o = (0, 0, Z^*)`, from the marker's
    estimated pose :math:`({}^c R_o, {}^c t_o)`:
    :math:`{}^{c^*} R_c = {}^c R_o^\top`,
    :math:`{}^{c^*} t_c = (0, 0, Z^*) - {}^{c^*} R_c\, {}^c t_o`. The camera moves at
    :math:`(v, \omega)` in its own frame, so
    :math:`\tfrac{d}{dt}{}^{c^*} t_c = {}^{c^*} R_c v` and

    .. math::

        L = \begin{bmatrix} {}^{c^*} R_c & 0 \\ 0 & L_{\theta u}\end{bmatrix}.

    With :math:`\dot e = -\lambda e` the camera goes on a straight line to its goal
    (a decoupled, Cartesian-optimal path) while the image is ignored: under a large
    rotation about an axis parallel to the image, with the marker off centre, its
    corners leave the image (Chaumette 1998, the failure PBVS is known for;
    ``scenes/scenarios/marker_visibility.toml``). ``depth`` is :math:`{}^c t_{o,z}`.
    Units and the depth coordinate are :class:`MarkerPoseDescriptor`'s.
    """

    name: str = "pose-camera"

    @property
    def feature_names(self) -> tuple[str, ...]:
        return ("tc.x", "tc.y", "tc.z", "tu.x", "tu.y", "tu.z")

    def _goal_target(self) -> np.ndarray:
        return np.array([0.0, 0.0, self.desired_depth])

    def _measure(self, detection, intrinsics: CameraIntrinsics) -> tuple[np.ndarray, float]:
        rotation, translation = self.pose(detection, intrinsics)
        return self.features_of_pose(rotation, translation, intrinsics), float(translation[2])

    def features_of_pose(self, rotation, translation, intrinsics: CameraIntrinsics) -> np.ndarray:
        camera = np.asarray(rotation).T  # c*R_c.
        return np.concatenate([self._goal_target() - camera @ translation, rotation_log(camera)])

    def desired(self, intrinsics: CameraIntrinsics) -> np.ndarray:
        return np.zeros(6)

    def _translation_rows(self, s: np.ndarray) -> np.ndarray:
        """The rows (3, 6) of L for :math:`{}^{c^*} t_c`: :math:`[{}^{c^*} R_c, 0]`."""
        return np.hstack([rotation_exp(s[3:]), np.zeros((3, 3))])

    def marker_pose(self, s: np.ndarray, intrinsics: CameraIntrinsics):
        s = np.asarray(s, dtype=float)
        camera = rotation_exp(s[3:])  # c*R_c.
        return camera.T, camera.T @ (self._goal_target() - s[:3])


@dataclass(frozen=True)
class Marker25DDescriptor(MarkerDescriptor):
    r"""2.5-D visual servoing (Malis, Chaumette & Boudet 1999) on the marker centre:
    :math:`s = (u, v, \log Z, \theta u)`, with :math:`(u, v)` the centre's image in
    **pixels** (:func:`diagonal_intersection`, measured in the image), :math:`Z` its
    depth (m; :math:`\log` of Z in metres) and :math:`\theta u` (rad) of
    :math:`{}^{c^*} R_c`, both from :func:`estimate_marker_pose`;
    :math:`s^* = (c_x, c_y, \log Z^*, 0)`, so the depth error is :math:`\log(Z/Z^*)`.
    With :math:`x = (u - c_x)/f`, :math:`y = (v - c_y)/f` (normalised):

    .. math::

        L = \begin{bmatrix}
          L_p(u, v, Z) \\
          0 \;\; 0 \;\; -1/Z \;\; -y \;\; x \;\; 0 \\
          0_{3\times3} \;\; L_{\theta u}
        \end{bmatrix},

    :math:`L_p` the pixel point matrix (the normalised rows scaled by f), the
    :math:`\log Z` row from :math:`\dot Z = -v_z - \omega_x Y + \omega_y X`. Rotation
    and translation are decoupled (:math:`L` is block triangular): no camera retreat,
    no local minima. :math:`Z` in :math:`L` is :math:`e^{s_3}`; ``depth`` is ignored.
    """

    name: str = "2.5d"
    recovers_pose = True

    @property
    def feature_names(self) -> tuple[str, ...]:
        return ("c.u", "c.v", "log_z", "tu.x", "tu.y", "tu.z")

    @property
    def feature_units(self) -> tuple[str, ...]:
        return ("px", "px", "1", "rad", "rad", "rad")

    @property
    def depth_coordinates(self) -> tuple[int, ...]:
        return (2,)

    def _measure(self, detection, intrinsics: CameraIntrinsics) -> tuple[np.ndarray, float]:
        rotation, translation = self.pose(detection, intrinsics)
        centre = diagonal_intersection(detection.corners)
        z = float(translation[2])
        return np.concatenate([centre, [np.log(z)], rotation_log(rotation.T)]), z

    def features_of_pose(self, rotation, translation, intrinsics: CameraIntrinsics) -> np.ndarray:
        """The centre's image is the projection of :math:`{}^ct_o` (the measured features
        take it from the corners, :func:`diagonal_intersection`: the same point)."""
        t = np.asarray(translation, dtype=float)
        centre = intrinsics.project(t[None, :])[0]
        return np.concatenate([centre, [np.log(t[2])], rotation_log(np.asarray(rotation).T)])

    def desired(self, intrinsics: CameraIntrinsics) -> np.ndarray:
        return np.array([intrinsics.cx, intrinsics.cy, np.log(self.desired_depth), 0.0, 0.0, 0.0])

    def interaction_matrix(
        self, s: np.ndarray, depth: float, intrinsics: CameraIntrinsics
    ) -> np.ndarray:
        del depth  # Z is in s.
        s = np.asarray(s, dtype=float)
        z = float(np.exp(s[2]))
        x = (s[0] - intrinsics.cx) / intrinsics.f
        y = (s[1] - intrinsics.cy) / intrinsics.f
        lmat = np.zeros((6, 6))
        lmat[:2] = point_interaction_matrix(s[:2], z, intrinsics)
        lmat[2] = [0.0, 0.0, -1.0 / z, -y, x, 0.0]
        lmat[3:, 3:] = theta_u_interaction(s[3:])
        return lmat

    def marker_pose(self, s: np.ndarray, intrinsics: CameraIntrinsics):
        s = np.asarray(s, dtype=float)
        z = float(np.exp(s[2]))
        centre = z * np.array(
            [(s[0] - intrinsics.cx) / intrinsics.f, (s[1] - intrinsics.cy) / intrinsics.f, 1.0]
        )
        return rotation_exp(s[3:]).T, centre

    def image_points(self, s: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
        return self._corners_of_pose(*self.marker_pose(s, intrinsics), intrinsics)


_CLASSES = {
    "points": MarkerPointsDescriptor,
    "pose": MarkerPoseDescriptor,
    "pose-camera": MarkerCameraPoseDescriptor,
    "2.5d": Marker25DDescriptor,
    "lines": MarkerLinesDescriptor,
}


def make_marker_descriptor(
    name: str, marker_size: float, desired_depth: float = DESIRED_DEPTH_M, **options
) -> MarkerDescriptor:
    """A marker descriptor by name (:data:`MARKER_DESCRIPTOR_NAMES`), for a marker of
    side ``marker_size`` (m) held with its centre at depth ``desired_depth`` (m).

    Args:
        options: The descriptor's own fields (``points``: ``depth_from``).

    Raises:
        InvalidDescriptor: For an unknown name or option, or an invalid size or depth.
    """
    if name not in _CLASSES:
        raise InvalidDescriptor(
            f"unknown marker descriptor {name!r} (choose from:"
            f" {', '.join(MARKER_DESCRIPTOR_NAMES)})" + hint(str(name), MARKER_DESCRIPTOR_NAMES)
        )
    cls = _CLASSES[name]
    allowed = {"depth_from"} if cls is MarkerPointsDescriptor else set()
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise InvalidDescriptor(
            f"unknown option(s) {', '.join(unknown)} for marker descriptor {name!r}"
            f" (options: {', '.join(sorted(allowed)) or 'none'})"
        )
    return cls(marker_size=marker_size, desired_depth=desired_depth, name=name, **options)
