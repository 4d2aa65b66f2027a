r"""Intrinsic calibration: ``K`` and the lens distortion from views of the board.

:func:`calibrate_intrinsics` checks the views, then runs ``cv2.calibrateCameraExtended``
(Zhang's method: homographies give a closed-form start, Levenberg-Marquardt then
minimises the reprojection error over :math:`K`, :math:`(k_1, k_2, p_1, p_2, k_3)` and
every view's board pose):

.. math::

    \min_{K, d, \{R_i, t_i\}} \sum_i \sum_{k \in V_i}
    \big\| \pi(K, d, R_i X_k + t_i) - u_{ik} \big\|^2

**Corner rejection.** A corner whose reprojection error exceeds
:data:`CORNER_REJECTION_FACTOR` times a robust RMS error is dropped and the solve
repeated once, from the first solution. The robust RMS is the median corner error
times :math:`1/\sqrt{\ln 2} \approx 1.20` (for Gaussian detection noise the error's
norm is Rayleigh-distributed, median :math:`\sigma\sqrt{2\ln 2}`, RMS
:math:`\sigma\sqrt 2`), so one bad view cannot raise the bar for the others. A
Rayleigh error exceeds 3 RMS with probability :math:`e^{-9} \approx 10^{-4}`, so
Gaussian noise loses nothing; real detections have heavier tails (on the synthetic
bench about 3 % of corners go, up to 1 px off, mostly next to an undetected marker,
where OpenCV sizes the ``cv2.cornerSubPix`` window from the other marker only).

It then reports the RMS error (px), each view's RMS error, the views whose error
exceeds :data:`OUTLIER_FACTOR` times the median (a blurred frame, a moved board), the
standard deviations OpenCV estimates for each intrinsic, each view's
``camera_T_board``, and the image's coverage by the corners
(:mod:`~qp_servo.calibration.coverage`: the image corners no view reached).

Refusals (:class:`~qp_servo.calibration.errors.CalibrationError`, one line each):
no board in any image; images of different sizes; fewer than ``min_views`` usable
views, a view being usable when it has at least ``min_corners`` corners, not all on
one line, and showing a board pose no earlier view shows (copies of one image, or
frames of a still camera, are one pose: :data:`DUPLICATE_PX`); views below that are
skipped and named in the result.

Every pixel quantity is in **OpenCV's convention** (pixel centres at integers):
``cx_qp = cx + 0.5`` (:mod:`qp_servo.calibration.camera_matrix`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from .board_pose import corners_collinear
from .camera_matrix import check_image_size
from .coverage import Coverage, image_coverage
from .detection import BoardDetection
from .errors import CalibrationError
from .transforms import pose

#: Fewest usable views :func:`calibrate_intrinsics` accepts. Eight pose-varied views
#: (several hundred corners with the default board) fix the 9 intrinsics to well
#: under a pixel; fewer let the distortion trade off against the focal length and the
#: principal point. Aim for 15-25, tilted by 20-50 deg, covering the image's corners.
MIN_VIEWS = 8
#: Fewest corners in a usable view: 4 fix a homography; 6 leave it overdetermined.
MIN_CORNERS = 6
#: Two views show the same board pose when they share at least this fraction of the
#: smaller one's corners and those corners lie within :data:`DUPLICATE_PX` of each
#: other (median): copies of one image, or frames of a camera that did not move.
DUPLICATE_SHARED_FRACTION = 0.5
#: Median distance (px) of the shared corners below which two views are one pose:
#: sensor noise moves a still board's corners by a few tenths of a pixel; a distinct
#: pose moves them by tens of pixels.
DUPLICATE_PX = 2.0
#: A view is an outlier when its RMS error exceeds this times the median view's.
OUTLIER_FACTOR = 3.0
#: A corner is rejected when its error exceeds this times the robust RMS error.
CORNER_REJECTION_FACTOR = 3.0
#: RMS over median of a 2-D Gaussian error's norm (Rayleigh): :math:`1/\sqrt{\ln 2}`.
RAYLEIGH_RMS_OVER_MEDIAN = 1.0 / np.sqrt(np.log(2.0))
#: Levenberg-Marquardt termination: 100 iterations or a relative change of 1e-12.
CALIBRATION_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)

#: Names of the intrinsics whose standard deviations are reported, in OpenCV's order.
INTRINSIC_NAMES = ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3")


@dataclass(frozen=True)
class IntrinsicsResult:
    """What :func:`calibrate_intrinsics` found.

    Attributes:
        K: 3x3 camera matrix, px, OpenCV's convention.
        distortion: (5,) ``(k1, k2, p1, p2, k3)``.
        image_size: ``(width, height)``, px.
        rms_px: RMS reprojection error over every corner kept, px.
        view_names: Names of the used views, in order.
        view_errors_px: (V,) each used view's RMS reprojection error, px.
        camera_T_board: Each used view's 4x4 board pose (board frame to optical frame,
            m), same order.
        outliers: Names of the used views whose error exceeds ``outlier_factor`` times
            the median (kept in the solution: look at them, remove them and calibrate
            again).
        skipped: ``{name: reason}`` of the views left out (no board, too few or
            collinear corners, the same board pose as an earlier view).
        rejected_corners: ``{name: corner ids}`` of the corners rejected as gross
            errors, for the views that had any.
        std_devs: ``{name: standard deviation}`` of fx, fy, cx, cy (px) and k1..k3,
            as OpenCV estimates them from the Jacobian at the optimum.
        corner_count: Corners used, over all views.
        coverage: The image cells the used corners fall in
            (:func:`~qp_servo.calibration.coverage.image_coverage`); its
            ``uncovered_corners`` name the image corners no view reached.
    """

    K: np.ndarray
    distortion: np.ndarray
    image_size: tuple[int, int]
    rms_px: float
    view_names: tuple[str, ...]
    view_errors_px: np.ndarray
    camera_T_board: tuple[np.ndarray, ...]
    outliers: tuple[str, ...]
    skipped: dict[str, str]
    rejected_corners: dict[str, tuple[int, ...]]
    std_devs: dict[str, float]
    corner_count: int
    coverage: Coverage | None = None

    def summary(self) -> str:
        """A few lines for a report: K, distortion, errors, outliers, skipped views."""
        K, d, s = self.K, self.distortion, self.std_devs
        rejected = sum(len(ids) for ids in self.rejected_corners.values())
        lines = [
            f"{len(self.view_names)} views, {self.corner_count} corners ({rejected} "
            f"rejected), RMS {self.rms_px:.3f} px (worst view {self.view_errors_px.max():.3f} px)",
            f"fx {K[0, 0]:.2f} +- {s['fx']:.2f}, fy {K[1, 1]:.2f} +- {s['fy']:.2f}, "
            f"cx {K[0, 2]:.2f} +- {s['cx']:.2f}, cy {K[1, 2]:.2f} +- {s['cy']:.2f} px "
            f"(OpenCV's pixel centres; +0.5 for qp_servo's)",
            "distortion k1 {:.5f} k2 {:.5f} p1 {:.6f} p2 {:.6f} k3 {:.5f}".format(*d),
        ]
        if self.coverage is not None:
            lines.append(self.coverage.summary())
        if self.outliers:
            lines.append(
                f"outlier views (> {OUTLIER_FACTOR:g} x median): {', '.join(self.outliers)}"
            )
        for name, reason in self.skipped.items():
            lines.append(f"skipped {name}: {reason}")
        return "\n".join(lines)


def _names(count: int, names: Sequence[str] | None) -> list[str]:
    if names is None:
        return [f"view {i}" for i in range(count)]
    names = [str(n) for n in names]
    if len(names) != count:
        raise CalibrationError(f"{len(names)} names for {count} detections")
    if len(set(names)) != count:
        raise CalibrationError("view names must be unique")
    return names


def _skipped_text(skipped: dict[str, str], shown: int = 3) -> str:
    if not skipped:
        return "none skipped"
    items = [f"{name}: {reason}" for name, reason in list(skipped.items())[:shown]]
    more = f" and {len(skipped) - shown} more" if len(skipped) > shown else ""
    return f"{len(skipped)} skipped: " + "; ".join(items) + more


def _common_size(
    detections: Sequence[BoardDetection | None],
    names: Sequence[str],
    image_size: tuple[int, int] | None,
) -> tuple[int, int]:
    sizes: dict[tuple[int, int], str] = {}
    for name, detection in zip(names, detections, strict=True):
        if detection is not None:
            sizes.setdefault(tuple(detection.image_size), name)
    if image_size is not None:
        sizes.setdefault(check_image_size(image_size), "image_size")
    if len(sizes) > 1:
        listed = ", ".join(f"{w}x{h} ({name})" for (w, h), name in sizes.items())
        raise CalibrationError(
            f"the images have different sizes: {listed}; calibrate each camera mode apart"
        )
    return next(iter(sizes))


def _usable(
    detections: Sequence[BoardDetection | None], names: Sequence[str], min_corners: int
) -> tuple[list[tuple[str, BoardDetection]], dict[str, str]]:
    skipped: dict[str, str] = {}
    used: list[tuple[str, BoardDetection]] = []
    for name, detection in zip(names, detections, strict=True):
        if detection is None or len(detection) == 0:
            skipped[name] = "no board found"
        elif len(detection) < min_corners:
            skipped[name] = f"{len(detection)} corners, fewer than {min_corners}"
        elif corners_collinear(detection.object_points):
            skipped[name] = "corners on one line"
        elif (same := _same_pose(detection, used)) is not None:
            skipped[name] = (
                f"the same board pose as {same[0]} (its corners within {same[1]:.2g} px)"
            )
        else:
            used.append((name, detection))
    return used, skipped


def _same_pose(
    detection: BoardDetection, used: Sequence[tuple[str, BoardDetection]]
) -> tuple[str, float] | None:
    """The first used view showing the same board pose as ``detection``
    (:data:`DUPLICATE_SHARED_FRACTION`, :data:`DUPLICATE_PX`) and the median distance
    of their shared corners, px; None if none."""
    for name, other in used:
        shared, mine, theirs = np.intersect1d(
            detection.ids, other.ids, assume_unique=True, return_indices=True
        )
        if len(shared) < DUPLICATE_SHARED_FRACTION * min(len(detection), len(other)):
            continue
        gap = np.linalg.norm(detection.image_points[mine] - other.image_points[theirs], axis=1)
        median = float(np.median(gap))
        if median < DUPLICATE_PX:
            return name, median
    return None


def _solve(
    views: Sequence[BoardDetection],
    size: tuple[int, int],
    flags: int,
    guess: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple:
    """``cv2.calibrateCameraExtended``'s outputs (rms, K, dist, rvecs, tvecs, std
    intrinsics, std extrinsics, per-view errors), from ``guess = (K, dist)`` if given."""
    objects = [d.object_points.reshape(-1, 1, 3) for d in views]
    images = [d.image_points.reshape(-1, 1, 2) for d in views]
    K, dist = (None, None) if guess is None else (guess[0].copy(), guess[1].copy())
    if guess is not None:
        flags |= cv2.CALIB_USE_INTRINSIC_GUESS
    return cv2.calibrateCameraExtended(
        objects, images, size, K, dist, flags=flags, criteria=CALIBRATION_CRITERIA
    )


def _errors(
    view: BoardDetection, K: np.ndarray, dist: np.ndarray, rvec: np.ndarray, tvec: np.ndarray
) -> np.ndarray:
    """Each corner's reprojection error at a view's pose, px."""
    projected, _ = cv2.projectPoints(view.object_points.reshape(-1, 1, 3), rvec, tvec, K, dist)
    return np.linalg.norm(projected.reshape(-1, 2) - view.image_points, axis=1)


def _keep(view: BoardDetection, mask: np.ndarray) -> BoardDetection:
    return BoardDetection(
        ids=view.ids[mask],
        image_points=view.image_points[mask],
        object_points=view.object_points[mask],
        image_size=view.image_size,
    )


def calibrate_intrinsics(
    detections: Sequence[BoardDetection | None],
    image_size: tuple[int, int] | None = None,
    names: Sequence[str] | None = None,
    min_views: int = MIN_VIEWS,
    min_corners: int = MIN_CORNERS,
    outlier_factor: float = OUTLIER_FACTOR,
    corner_rejection_factor: float | None = CORNER_REJECTION_FACTOR,
    fix_k3: bool = False,
) -> IntrinsicsResult:
    """``K`` and ``(k1, k2, p1, p2, k3)`` from board detections in several images.

    Args:
        detections: One entry per image: its :func:`~qp_servo.calibration.detect_board`
            result, ``None`` where no board was found (skipped, named).
        image_size: ``(width, height)`` px; default the detections' own (which must
            agree with it when both are given).
        names: One name per image (file names, frame numbers), for the report;
            default ``"view 0"``, ``"view 1"``...
        min_views: Fewest usable views (default :data:`MIN_VIEWS`).
        min_corners: Fewest corners in a usable view (default :data:`MIN_CORNERS`,
            at least 4).
        outlier_factor: A view is named an outlier above this times the median view
            error.
        corner_rejection_factor: Corners above this times the robust RMS error are
            dropped and the solve repeated (``None``: keep every corner).
        fix_k3: Hold ``k3 = 0`` (``cv2.CALIB_FIX_K3``): for narrow lenses, whose views
            never reach the radius where :math:`r^6` matters.

    Returns:
        The intrinsics, their errors and every view's board pose.

    Raises:
        CalibrationError: No board in any image; images of different sizes; fewer
            than ``min_views`` usable views.
    """
    names = _names(len(detections), names)
    if min_corners < 4:
        raise CalibrationError(f"min_corners must be at least 4, got {min_corners}")
    if all(d is None or len(d) == 0 for d in detections):
        raise CalibrationError(
            f"no board corner found in any of the {len(detections)} images: check the "
            f"board's squares, dictionary and legacy pattern against the printed board"
        )
    size = _common_size(detections, names, image_size)
    used, skipped = _usable(detections, names, min_corners)
    if len(used) < min_views:
        raise CalibrationError(
            f"{len(used)} usable views, at least {min_views} needed ({_skipped_text(skipped)}); "
            f"add views that show the board tilted and near the image's corners"
        )

    views = [d for _, d in used]
    flags = cv2.CALIB_FIX_K3 if fix_k3 else 0
    solution = _solve(views, size, flags)
    rejected: dict[str, tuple[int, ...]] = {}
    if corner_rejection_factor is not None:
        _, K, dist, rvecs, tvecs = solution[:5]
        errors = [_errors(v, K, dist, r, t) for v, r, t in zip(views, rvecs, tvecs, strict=True)]
        robust_rms = RAYLEIGH_RMS_OVER_MEDIAN * float(np.median(np.concatenate(errors)))
        masks = [e <= corner_rejection_factor * robust_rms for e in errors]
        for (name, view), mask in zip(used, masks, strict=True):
            if not mask.all():
                rejected[name] = tuple(int(i) for i in view.ids[~mask])
        # Rejection never takes a view below min_corners: such a view keeps its corners.
        if rejected:
            views = [
                _keep(view, mask) if mask.sum() >= min_corners else view
                for view, mask in zip(views, masks, strict=True)
            ]
            solution = _solve(views, size, flags, guess=(K, dist))

    rms, K, dist, rvecs, tvecs, std_intrinsics, _, view_errors = solution
    view_errors = np.asarray(view_errors, dtype=np.float64).reshape(-1)
    median = float(np.median(view_errors))
    outliers = tuple(
        name for (name, _), e in zip(used, view_errors, strict=True) if e > outlier_factor * median
    )
    std = np.asarray(std_intrinsics, dtype=np.float64).reshape(-1)[: len(INTRINSIC_NAMES)]
    return IntrinsicsResult(
        K=np.asarray(K, dtype=np.float64),
        distortion=np.asarray(dist, dtype=np.float64).reshape(-1)[:5],
        image_size=size,
        rms_px=float(rms),
        view_names=tuple(name for name, _ in used),
        view_errors_px=view_errors,
        camera_T_board=tuple(pose(r, t) for r, t in zip(rvecs, tvecs, strict=True)),
        outliers=outliers,
        skipped=skipped,
        rejected_corners=rejected,
        std_devs={n: float(s) for n, s in zip(INTRINSIC_NAMES, std, strict=True)},
        corner_count=int(sum(len(v) for v in views)),
        coverage=image_coverage([v.image_points for v in views], size),
    )
