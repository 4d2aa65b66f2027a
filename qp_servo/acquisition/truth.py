r"""How far a calibration is from the simulation's truth: the figures of
docs/calibration.md and of the tests.

- :func:`intrinsics_errors`: the focal lengths' relative errors (%), the principal
  point's errors (px), and :func:`undistortion_error`;
- :func:`undistortion_error`: over a grid of image points covering the central
  ``fraction`` of the image, the largest distance between the pinhole positions the
  estimated and the true models give the *same* distorted pixels, each in its own
  pinhole (OpenCV's ``undistortPoints`` with ``P = K``, as
  ``benchmarks/calibration_accuracy.py`` measures it), px;
- :func:`mount_error`: the distance (mm) and angle (deg) between two mounts.
"""

from __future__ import annotations

import numpy as np

from ..calibration.distortion import undistort_points
from ..calibration.transforms import difference
from ..lens import Lens

#: The grid of :func:`undistortion_error`: points across and down.
GRID = (33, 25)


def undistortion_error(estimated: Lens, truth: Lens, fraction: float = 0.8) -> float:
    """The largest undistortion gap over the central ``fraction`` of the image, px
    (module docstring)."""
    margin = (1.0 - fraction) / 2.0
    u, v = np.meshgrid(
        np.linspace(margin * truth.width, (1 - margin) * truth.width, GRID[0]),
        np.linspace(margin * truth.height, (1 - margin) * truth.height, GRID[1]),
    )
    grid = np.stack([u.ravel(), v.ravel()], axis=1) - 0.5  # OpenCV's convention.
    gap = undistort_points(grid, estimated.K_opencv, np.array(estimated.distortion))
    gap -= undistort_points(grid, truth.K_opencv, np.array(truth.distortion))
    return float(np.linalg.norm(gap, axis=1).max())


def intrinsics_errors(estimated: Lens, truth: Lens) -> dict[str, float]:
    """``fx_error_pct``, ``fy_error_pct`` (%), ``cx_error_px``, ``cy_error_px`` (px,
    signed: estimated - true) and ``undistortion_error_px`` (:func:`undistortion_error`)."""
    return {
        "fx_error_pct": 100.0 * (estimated.fx / truth.fx - 1.0),
        "fy_error_pct": 100.0 * (estimated.fy / truth.fy - 1.0),
        "cx_error_px": estimated.cx - truth.cx,
        "cy_error_px": estimated.cy - truth.cy,
        "undistortion_error_px": undistortion_error(estimated, truth),
    }


def mount_error(estimated: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    """``(mm, deg)`` between two 4x4 mounts."""
    return difference(truth, estimated)
