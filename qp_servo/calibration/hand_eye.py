r"""Hand-eye calibration: the camera's mount on the flange, from flange and board poses.

An eye-in-hand camera sees a board that stays put in the robot's base frame. Pose
:math:`i` gives the flange pose :math:`F_i` = ``base_T_flange`` (from the encoders and
the arm's kinematics) and the board pose :math:`C_i` = ``camera_T_board``
(:func:`~qp_servo.calibration.estimate_board_pose`). The mount
:math:`X` = ``flange_T_camera`` (camera = the **optical frame**: :math:`x` right,
:math:`y` down, :math:`z` forward) makes the board's pose in the base the same from
every pose, :math:`F_i X C_i = F_j X C_j`, i.e. for each pair :math:`(i, j)`

.. math::

    A_{ij} X = X B_{ij}, \qquad A_{ij} = F_j^{-1} F_i, \quad B_{ij} = C_j C_i^{-1}.

:func:`calibrate_hand_eye` runs every method of ``cv2.calibrateHandEye`` (Tsai-Lenz,
Park-Martin, Horaud-Dornaika: rotation then translation; Andreff, Daniilidis: both at
once) and reports

- their **spread**: each method's distance to the median translation (component-wise
  median, mm) and to the medoid rotation (the method's rotation with the least summed
  angle to the others', deg) -- methods that disagree by more than the noise say the
  data, not the method, is the problem;
- each method's **residuals** over every pair :math:`i < j`: the pose
  :math:`E_{ij} = (A_{ij} X)^{-1} X B_{ij}` (identity when the equation holds exactly)
  as a translation (mm) and an angle (deg);
- the **chosen** mount: the method with the smallest RMS translation residual (a
  rotation error of :math:`X` shows there too, through the lever arm of each motion's
  translation), and the board's pose in the base it implies, with each pose's
  deviation from it.

**Degenerate motions** are refused (:class:`~qp_servo.calibration.errors.CalibrationError`):
fewer than :data:`MIN_POSES` poses; relative rotations all smaller than
:data:`MIN_PAIR_ROTATION_DEG`; or rotation axes (of the :math:`A_{ij}` rotating by at
least that much) all nearly parallel. With all axes along one direction the
translation of :math:`X` along it is unobservable. The spread is measured by the
second singular value :math:`\sigma_2` of the stacked unit axes :math:`a_{ij}` (rows),
normalised as :math:`\sigma_2/\sqrt{n}` (the square root of the second eigenvalue of
:math:`\frac1n\sum a a^T`, sign-free): 0 for one axis, :math:`\sin(\varphi/2)` for two
axes :math:`\varphi` apart in equal numbers. The *smallest* singular value would
refuse axes that span a plane, which determine :math:`X` fully.
Poses are also refused when a pair's rotation angles disagree
(:math:`\angle A_{ij} = \angle B_{ij}` holds for any rigid :math:`X`) by more than
``max_angle_mismatch_deg``: flange and board poses are paired wrongly (out of sync)
or the board moved. (An inverted list, ``flange_T_base`` or ``board_T_camera``, keeps
every angle and passes this check; it shows as large residuals and a wide spread of
the methods.)

**Outlier views.** Before solving, each view gets a consistency score that needs no
mount: a motion's translation along its own screw axis is the same seen from the
flange and from the camera (:math:`A = X B X^{-1}` keeps the axis' pitch), so for
every pair rotating by at least :data:`MIN_PAIR_ROTATION_DEG`,
:math:`\big||t_A \cdot \omega_A| - |t_B \cdot \omega_B|\big|` (mm, :math:`\omega`
the unit axis) is noise only. A view's score is the median over its pairs, so one bad
view raises its own score and only one pair of each other view's. A view is dropped
(named in :attr:`HandEyeResult.dropped`) when its score exceeds the views' median by
more than :data:`OUTLIER_MADS` robust standard deviations (1.4826 MAD) and by more
than :data:`OUTLIER_FLOOR_MM`; if fewer than ``min_poses`` views remain, the set is
refused. A pose farther than :data:`MAX_POSE_TRANSLATION_M` from its frame's origin is
refused before anything else, naming the view.

**Residual bound.** A mount whose RMS translation or rotation residual exceeds
``max_residual_mm`` / ``max_residual_deg`` (:data:`MAX_RESIDUAL_RMS_MM`,
:data:`MAX_RESIDUAL_RMS_DEG`) is refused, naming the view whose board pose in the base
deviates most. A method OpenCV cannot run on the set (``cv2.error``, e.g. Andreff's
on a flange that turns about its own origin; a NaN; or Tsai-Lenz's identity with "not
enough informative motions" on small rotations, which OpenCV only logs) is left out
and named in :attr:`HandEyeResult.failed_methods`; the others still give the mount.
OpenCV's own log is silenced during the solve, so stderr carries only the caller's
lines.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from .errors import CalibrationError
from .transforms import (
    check_poses,
    differences,
    invert,
    mean_pose,
    pose,
    rotation_angle_deg,
    rotation_angles_deg,
)

#: The methods of ``cv2.calibrateHandEye``, by name.
METHODS: dict[str, int] = {
    "tsai": cv2.CALIB_HAND_EYE_TSAI,
    "park": cv2.CALIB_HAND_EYE_PARK,
    "horaud": cv2.CALIB_HAND_EYE_HORAUD,
    "andreff": cv2.CALIB_HAND_EYE_ANDREFF,
    "daniilidis": cv2.CALIB_HAND_EYE_DANIILIDIS,
}
#: Fewest poses accepted. Three (two motions with non-parallel axes) are OpenCV's
#: algebraic minimum; five leave redundancy, so the residuals and the methods' spread
#: say something. Aim for 10-20, with rotations of 20-40 deg about varied axes.
MIN_POSES = 5
#: Pairs whose flange rotation is smaller than this (deg) carry no reliable axis.
MIN_PAIR_ROTATION_DEG = 2.0
#: Smallest accepted axis spread :math:`\sigma_2/\sqrt n` (two axes 11.5 deg apart give
#: 0.1); below it the mount's translation along the common axis is ill-conditioned.
MIN_AXIS_SPREAD = 0.1
#: Largest accepted difference between the rotation angles of a pair's A and B, deg.
MAX_ANGLE_MISMATCH_DEG = 2.0
#: A view is an outlier when its consistency score (module docstring) exceeds the
#: median by this many robust standard deviations (1.4826 MAD): 5 leaves a Gaussian
#: score a chance under 1e-6 of being dropped.
OUTLIER_MADS = 5.0
#: ... and by at least this much, mm: on the synthetic bench (12 rendered views, 0.8 px
#: blur) the scores are under 0.02 mm, so a clean set whose MAD is tiny drops nothing
#: for a sub-millimetre spread.
OUTLIER_FLOOR_MM = 2.0
#: Largest accepted RMS of the chosen mount's AX = XB translation residuals, mm. The
#: synthetic bench leaves 0.08 mm; a real arm adds its kinematic error and the board
#: poses' (a few tenths of a mm at half a metre), far below 5 mm. Above it the poses
#: and the images do not describe one rigid mount (wrong units, a moving board, a
#: frame mix-up), and no mount from them can be trusted.
MAX_RESIDUAL_RMS_MM = 5.0
#: Largest accepted RMS of its rotation residuals, deg (the bench: 0.016 deg).
MAX_RESIDUAL_RMS_DEG = 0.5
#: Largest accepted distance of a flange from the base, or of a board from the
#: camera, m: the largest arms reach about 4 m; a larger value is a unit error (mm
#: for m) or a corrupted reading.
MAX_POSE_TRANSLATION_M = 10.0
#: Robust standard deviation over MAD for Gaussian data.
MAD_TO_SIGMA = 1.4826


@dataclass(frozen=True)
class MethodEstimate:
    """One OpenCV method's mount and how it fares.

    Attributes:
        flange_T_camera: 4x4, optical frame to flange frame, m.
        translation_from_median_mm: Distance of its translation to the methods'
            component-wise median, mm.
        rotation_from_median_deg: Angle of its rotation to the methods' medoid, deg.
        residual_translation_rms_mm: RMS over pairs of the AX = XB translation residual.
        residual_rotation_rms_deg: RMS over pairs of the AX = XB rotation residual.
    """

    flange_T_camera: np.ndarray
    translation_from_median_mm: float
    rotation_from_median_deg: float
    residual_translation_rms_mm: float
    residual_rotation_rms_deg: float


@dataclass(frozen=True)
class HandEyeResult:
    """What :func:`calibrate_hand_eye` found.

    Attributes:
        flange_T_camera: The chosen mount, 4x4, optical frame to flange frame, m.
        method: The chosen method's name (a key of :data:`METHODS`).
        estimates: Every method's :class:`MethodEstimate`, by name.
        pairs: (M, 2) the pose pairs ``(i, j)``, ``i < j``, of the residuals.
        residual_translation_mm: (M,) the chosen mount's translation residual per pair.
        residual_rotation_deg: (M,) its rotation residual per pair.
        base_T_board: The board's pose in the base implied by the chosen mount (the
            mean of :math:`F_i X C_i`), 4x4, m.
        pose_translation_mm: (N,) each pose's board position's distance to that mean.
        pose_rotation_deg: (N,) each pose's board rotation's angle to that mean.
        axis_spread: :math:`\\sigma_2/\\sqrt n` of the flange's relative rotation axes.
        max_angle_mismatch_deg: Largest :math:`|\\angle A_{ij} - \\angle B_{ij}|`.
        view_names: The names of the views used (the poses' order, dropped ones
            left out); ``pairs`` and ``pose_*`` index this list.
        dropped: ``{view name: reason}`` of the views left out as outliers.
        consistency_mm: ``{view name: score}``, mm, of every view given (module
            docstring).
        failed_methods: ``{method: OpenCV's message}`` of the methods that could not
            run on the set (left out of ``estimates``).
    """

    flange_T_camera: np.ndarray
    method: str
    estimates: dict[str, MethodEstimate]
    pairs: np.ndarray
    residual_translation_mm: np.ndarray
    residual_rotation_deg: np.ndarray
    base_T_board: np.ndarray
    pose_translation_mm: np.ndarray
    pose_rotation_deg: np.ndarray
    axis_spread: float
    max_angle_mismatch_deg: float
    view_names: tuple[str, ...] = ()
    dropped: dict[str, str] = field(default_factory=dict)
    consistency_mm: dict[str, float] = field(default_factory=dict)
    failed_methods: dict[str, str] = field(default_factory=dict)

    @property
    def spread_mm(self) -> float:
        """Largest distance of a method's translation to the median, mm."""
        return max(e.translation_from_median_mm for e in self.estimates.values())

    @property
    def spread_deg(self) -> float:
        """Largest angle of a method's rotation to the medoid, deg."""
        return max(e.rotation_from_median_deg for e in self.estimates.values())

    def summary(self) -> str:
        """A few lines for a report: the mount, the residuals and the methods' spread."""
        t = 1000.0 * self.flange_T_camera[:3, 3]
        rotvec = np.rad2deg(Rotation.from_matrix(self.flange_T_camera[:3, :3]).as_rotvec())
        lines = [
            f"flange_T_camera ({self.method}): t = [{t[0]:.2f}, {t[1]:.2f}, {t[2]:.2f}] mm, "
            f"rotation vector [{rotvec[0]:.3f}, {rotvec[1]:.3f}, {rotvec[2]:.3f}] deg",
            f"AX = XB residuals over {len(self.pairs)} pairs: RMS "
            f"{np.sqrt(np.mean(self.residual_translation_mm**2)):.3f} mm, "
            f"{np.sqrt(np.mean(self.residual_rotation_deg**2)):.4f} deg; board in base "
            f"within {self.pose_translation_mm.max():.3f} mm, "
            f"{self.pose_rotation_deg.max():.4f} deg",
            f"methods' spread: {self.spread_mm:.3f} mm, {self.spread_deg:.4f} deg; "
            f"axis spread {self.axis_spread:.2f}",
        ]
        for name, e in self.estimates.items():
            lines.append(
                f"  {name:<10} {e.translation_from_median_mm:7.3f} mm "
                f"{e.rotation_from_median_deg:7.4f} deg from median; residual RMS "
                f"{e.residual_translation_rms_mm:.3f} mm "
                f"{e.residual_rotation_rms_deg:.4f} deg"
            )
        for name, message in self.failed_methods.items():
            lines.append(f"  {name} failed (left out): {message}")
        for name, reason in self.dropped.items():
            lines.append(f"dropped {name}: {reason}")
        return "\n".join(lines)


def _pair_motions(
    flanges: Sequence[np.ndarray], boards: Sequence[np.ndarray]
) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray]]:
    pairs, a, b = [], [], []
    for i in range(len(flanges)):
        for j in range(i + 1, len(flanges)):
            pairs.append((i, j))
            a.append(invert(flanges[j]) @ flanges[i])
            b.append(boards[j] @ invert(boards[i]))
    return np.array(pairs, dtype=np.int64).reshape(-1, 2), a, b


def axis_spread(
    rotations: Sequence[np.ndarray], min_angle_deg: float = MIN_PAIR_ROTATION_DEG
) -> tuple[float, int]:
    r"""The spread :math:`\sigma_2/\sqrt n` of the rotation axes of the rotations
    (3x3) turning by at least ``min_angle_deg``, and that count :math:`n` (the module
    docstring says why :math:`\sigma_2`)."""
    rotvecs = Rotation.from_matrix(np.stack(rotations)).as_rotvec()
    angles = np.linalg.norm(rotvecs, axis=1)
    keep = angles >= np.deg2rad(min_angle_deg)
    if keep.sum() < 2:
        return 0.0, int(keep.sum())
    axes = rotvecs[keep] / angles[keep, None]
    singular = np.linalg.svd(axes, compute_uv=False)
    return float(singular[1] / np.sqrt(len(axes))), int(keep.sum())


def _residuals(
    X: np.ndarray, a: Sequence[np.ndarray], b: Sequence[np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    # |t(E_ij)| = |t(XB) - t(AX)| and angle(E_ij) = angle(R_AX^T R_XB): differences().
    values = differences(np.stack(a) @ X, X @ np.stack(b))
    return values[:, 0], values[:, 1]


def _medoid_rotation(rotations: Sequence[np.ndarray]) -> np.ndarray:
    stack = np.stack(rotations)
    costs = [rotation_angles_deg(r.T @ stack).sum() for r in stack]
    return stack[int(np.argmin(costs))]


def calibrate_hand_eye(
    base_T_flange: Sequence[np.ndarray],
    camera_T_board: Sequence[np.ndarray],
    min_poses: int = MIN_POSES,
    min_axis_spread: float = MIN_AXIS_SPREAD,
    max_angle_mismatch_deg: float = MAX_ANGLE_MISMATCH_DEG,
    names: Sequence[str] | None = None,
    max_residual_mm: float = MAX_RESIDUAL_RMS_MM,
    max_residual_deg: float = MAX_RESIDUAL_RMS_DEG,
) -> HandEyeResult:
    """The camera's mount ``flange_T_camera`` from paired flange and board poses.

    Args:
        base_T_flange: N flange poses, 4x4, flange frame to base frame, m.
        camera_T_board: The N board poses seen at the same instants, 4x4, board frame
            to the camera's optical frame, m.
        min_poses: Fewest poses (default :data:`MIN_POSES`, at least 3), also after
            dropping outliers.
        min_axis_spread: Smallest accepted axis spread (default :data:`MIN_AXIS_SPREAD`).
        max_angle_mismatch_deg: Largest accepted ``|angle(A_ij) - angle(B_ij)|``, deg.
        names: One name per pose (image names), for the messages; default
            ``"pose 0"``, ``"pose 1"``...
        max_residual_mm: Largest accepted RMS translation residual of the chosen
            mount, mm (default :data:`MAX_RESIDUAL_RMS_MM`).
        max_residual_deg: Largest accepted RMS rotation residual, deg (default
            :data:`MAX_RESIDUAL_RMS_DEG`).

    Returns:
        The chosen mount, every method's, their spread and residuals, the views
        dropped as outliers and the methods that could not run.

    Raises:
        CalibrationError: Lists of different lengths, a pose that is not a rigid
            transform or is absurdly far, too few poses (before or after dropping
            outliers), too little rotation, nearly parallel axes, inconsistent pairs,
            or residuals beyond the bound.
    """
    if len(base_T_flange) != len(camera_T_board):
        raise CalibrationError(
            f"{len(base_T_flange)} flange poses but {len(camera_T_board)} board poses: "
            f"one board pose per flange pose"
        )
    min_poses = max(3, int(min_poses))
    if len(base_T_flange) < min_poses:
        raise CalibrationError(
            f"{len(base_T_flange)} poses, at least {min_poses} needed for a hand-eye "
            f"calibration (aim for 10-20, rotated about varied axes)"
        )
    names = _names(len(base_T_flange), names)
    flanges = check_poses(base_T_flange, "base_T_flange")
    boards = check_poses(camera_T_board, "camera_T_board")
    _check_distances(flanges, boards, names)
    pairs, a, b = _pair_motions(flanges, boards)
    scores = consistency_scores(pairs, a, b, len(flanges))
    dropped = _outliers(scores, names)
    if dropped:
        keep = [i for i, n in enumerate(names) if n not in dropped]
        if len(keep) < min_poses:
            raise CalibrationError(
                f"{len(dropped)} of {len(names)} views are inconsistent with the others "
                f"({', '.join(list(dropped)[:3])}), {len(keep)} left, at least {min_poses} "
                "needed: check those views' robot poses"
            )
        flanges = [flanges[i] for i in keep]
        boards = [boards[i] for i in keep]
        kept_names = [names[i] for i in keep]
        pairs, a, b = _pair_motions(flanges, boards)
    else:
        kept_names = list(names)

    spread, mismatch = _check_motions(pairs, a, b, min_axis_spread, max_angle_mismatch_deg)
    mounts, failed = _solve(flanges, boards)
    median_t = np.median([m[:3, 3] for m in mounts.values()], axis=0)
    medoid = _medoid_rotation([m[:3, :3] for m in mounts.values()])
    estimates, residuals = {}, {}
    for name, X in mounts.items():
        translation_mm, rotation_deg = _residuals(X, a, b)
        residuals[name] = (translation_mm, rotation_deg)
        estimates[name] = MethodEstimate(
            flange_T_camera=X,
            translation_from_median_mm=1000.0 * float(np.linalg.norm(X[:3, 3] - median_t)),
            rotation_from_median_deg=rotation_angle_deg(medoid.T @ X[:3, :3]),
            residual_translation_rms_mm=float(np.sqrt(np.mean(translation_mm**2))),
            residual_rotation_rms_deg=float(np.sqrt(np.mean(rotation_deg**2))),
        )
    chosen = min(estimates, key=lambda n: estimates[n].residual_translation_rms_mm)
    X = mounts[chosen]
    in_base = [f @ X @ c for f, c in zip(flanges, boards, strict=True)]
    base_T_board = mean_pose(in_base)
    deviations = differences(np.broadcast_to(base_T_board, (len(in_base), 4, 4)), np.stack(in_base))
    _check_residuals(
        estimates[chosen], chosen, deviations, kept_names, max_residual_mm, max_residual_deg
    )
    return HandEyeResult(
        flange_T_camera=X,
        method=chosen,
        estimates=estimates,
        pairs=pairs,
        residual_translation_mm=residuals[chosen][0],
        residual_rotation_deg=residuals[chosen][1],
        base_T_board=base_T_board,
        pose_translation_mm=deviations[:, 0],
        pose_rotation_deg=deviations[:, 1],
        axis_spread=spread,
        max_angle_mismatch_deg=float(mismatch.max()),
        view_names=tuple(kept_names),
        dropped=dropped,
        consistency_mm={n: float(v) for n, v in zip(names, scores, strict=True)},
        failed_methods=failed,
    )


def _names(count: int, names: Sequence[str] | None) -> list[str]:
    if names is None:
        return [f"pose {i}" for i in range(count)]
    names = [str(n) for n in names]
    if len(names) != count or len(set(names)) != count:
        raise CalibrationError(f"{len(names)} names for {count} poses: one unique name each")
    return names


def _check_distances(
    flanges: Sequence[np.ndarray], boards: Sequence[np.ndarray], names: Sequence[str]
) -> None:
    """Refuse a pose farther than :data:`MAX_POSE_TRANSLATION_M`, naming its view."""
    for what, poses in (("base_T_flange", flanges), ("camera_T_board", boards)):
        for name, p in zip(names, poses, strict=True):
            largest = float(np.max(np.abs(p[:3, 3])))
            if largest > MAX_POSE_TRANSLATION_M:
                raise CalibrationError(
                    f"{name}: {what} is {largest:.4g} m from its frame's origin (more than "
                    f"{MAX_POSE_TRANSLATION_M:g} m): a unit error or a corrupted pose"
                )


def consistency_scores(
    pairs: np.ndarray, a: Sequence[np.ndarray], b: Sequence[np.ndarray], count: int
) -> np.ndarray:
    r"""Each of ``count`` views' consistency score, mm: the median over its pairs
    rotating by at least :data:`MIN_PAIR_ROTATION_DEG` of
    :math:`\big||t_A \cdot \omega_A| - |t_B \cdot \omega_B|\big|` (module docstring);
    0 for a view in no such pair."""
    rot_a = Rotation.from_matrix(np.stack(a)[:, :3, :3]).as_rotvec()
    rot_b = Rotation.from_matrix(np.stack(b)[:, :3, :3]).as_rotvec()
    angle_a = np.linalg.norm(rot_a, axis=1)
    angle_b = np.linalg.norm(rot_b, axis=1)
    rotating = np.minimum(angle_a, angle_b) >= np.deg2rad(MIN_PAIR_ROTATION_DEG)
    safe_a = np.where(rotating, angle_a, 1.0)[:, None]
    safe_b = np.where(rotating, angle_b, 1.0)[:, None]
    pitch_a = np.abs(np.sum(np.stack(a)[:, :3, 3] * rot_a / safe_a, axis=1))
    pitch_b = np.abs(np.sum(np.stack(b)[:, :3, 3] * rot_b / safe_b, axis=1))
    mismatch = 1000.0 * np.abs(pitch_a - pitch_b)
    scores = np.zeros(count)
    for view in range(count):
        mine = rotating & ((pairs[:, 0] == view) | (pairs[:, 1] == view))
        if mine.any():
            scores[view] = float(np.median(mismatch[mine]))
    return scores


def _outliers(scores: np.ndarray, names: Sequence[str]) -> dict[str, str]:
    """``{name: reason}`` of the views whose score breaks the module docstring's rule."""
    median = float(np.median(scores))
    sigma = MAD_TO_SIGMA * float(np.median(np.abs(scores - median)))
    bound = median + max(OUTLIER_MADS * sigma, OUTLIER_FLOOR_MM)
    return {
        name: (
            f"inconsistent with the other views (screw-pitch mismatch {score:.3g} mm, "
            f"median {median:.3g} mm, bound {bound:.3g} mm): check its robot pose"
        )
        for name, score in zip(names, scores, strict=True)
        if score > bound
    }


def _check_residuals(
    estimate: MethodEstimate,
    method: str,
    deviations: np.ndarray,
    names: Sequence[str],
    max_residual_mm: float,
    max_residual_deg: float,
) -> None:
    """Refuse a chosen mount whose RMS residuals exceed the bounds, naming the view
    whose board pose in the base deviates most."""
    rms_mm, rms_deg = estimate.residual_translation_rms_mm, estimate.residual_rotation_rms_deg
    if rms_mm <= max_residual_mm and rms_deg <= max_residual_deg:
        return
    worst = int(np.argmax(deviations[:, 0]))
    raise CalibrationError(
        f"AX = XB residuals of the best mount ({method}): RMS {rms_mm:.3g} mm, "
        f"{rms_deg:.3g} deg, more than {max_residual_mm:g} mm or {max_residual_deg:g} deg: "
        f"the poses and images do not describe one rigid mount (worst view {names[worst]}, "
        f"its board {deviations[worst, 0]:.3g} mm from the mean); check the poses' units "
        "and frames and that the board stayed put"
    )


def _check_motions(
    pairs: np.ndarray,
    a: list[np.ndarray],
    b: list[np.ndarray],
    min_axis_spread: float,
    max_angle_mismatch_deg: float,
) -> tuple[float, np.ndarray]:
    """The flange motions' axis spread and each pair's angle mismatch (deg), after
    refusing motions that cannot give a mount (:func:`calibrate_hand_eye`'s errors)."""
    spread, rotating = axis_spread([m[:3, :3] for m in a])
    if rotating < 2:
        raise CalibrationError(
            f"the flange barely rotates: fewer than 2 pose pairs rotate by "
            f"{MIN_PAIR_ROTATION_DEG:g} deg or more; rotate it 20-40 deg between poses"
        )
    if spread < min_axis_spread:
        raise CalibrationError(
            f"the flange's rotations are all about nearly one axis (axis spread "
            f"{spread:.3f} < {min_axis_spread:g}): the mount's translation along it is "
            f"unobservable; rotate about at least two different axes"
        )
    angles_a = rotation_angles_deg(np.stack(a)[:, :3, :3])
    angles_b = rotation_angles_deg(np.stack(b)[:, :3, :3])
    mismatch = np.abs(angles_a - angles_b)
    worst = int(np.argmax(mismatch))
    if mismatch[worst] > max_angle_mismatch_deg:
        i, j = pairs[worst]
        raise CalibrationError(
            f"poses {i} and {j}: the flange turns {angles_a[worst]:.1f} deg but the board "
            f"{angles_b[worst]:.1f} deg; flange and board poses are paired wrongly "
            f"(out of sync) or the board moved"
        )
    return spread, mismatch


def _solve(
    flanges: list[np.ndarray], boards: list[np.ndarray]
) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Every OpenCV method's mount (:data:`METHODS`) that gives a finite one, and
    ``{method: why}`` of the others (OpenCV raised, or returned NaN)."""
    arguments = (
        [f[:3, :3] for f in flanges],
        [f[:3, 3] for f in flanges],
        [c[:3, :3] for c in boards],
        [c[:3, 3] for c in boards],
    )
    mounts, failed = {}, {}
    for name, method in METHODS.items():
        try:
            rotation, translation = _quietly(cv2.calibrateHandEye, *arguments, method=method)
        except cv2.error as error:
            failed[name] = _opencv_message(error)
            continue
        if not (np.all(np.isfinite(rotation)) and np.all(np.isfinite(translation))):
            failed[name] = "no finite result"  # A method may fail on a set: NaN.
        elif np.array_equal(rotation, np.eye(3)) and not np.any(translation):
            # Tsai-Lenz's failure ("not enough informative motions", logged by OpenCV).
            failed[name] = "returned the identity: not enough informative motions"
        else:
            mounts[name] = pose(rotation, translation)
    if not mounts:
        raise CalibrationError(
            f"hand-eye: every method failed on these {len(flanges)} poses (no finite "
            "result): check that the flange and board poses belong together"
        )
    return mounts, failed


def _quietly(function: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """``function(*args, **kwargs)`` with OpenCV's log silenced (its methods log their
    failures on stderr; here they are named in the result instead), the log level
    restored after."""
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    try:
        return function(*args, **kwargs)
    finally:
        cv2.utils.logging.setLogLevel(level)


def _opencv_message(error: cv2.error) -> str:
    """The last line of an OpenCV error without its source location: ``"Rotation
    normalization issue: determinant(R) is null in function 'normalizeRotation'"``."""
    text = str(error).strip().splitlines()[-1] if str(error).strip() else "cv2.error"
    if "error: (" in text:
        text = text.split("error: (", 1)[1].split(") ", 1)[-1]
    return text
