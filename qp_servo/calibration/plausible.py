r"""Plausibility of a camera model and of a camera mount: the values no real camera has,
refused before a loop uses them.

A file can be well formed and still describe no camera: a principal point outside the
image, pixels ten times taller than wide, a focal length of 1e300 px, or a distortion
whose radial mapping turns back inside the image (two rays on one pixel: no
undistortion is defined there). :func:`check_intrinsics` refuses each with one line
naming the value; :func:`check_mount` refuses a mount that cannot be an eye-in-hand
camera's.

**Radial monotonicity.** With ideal normalised radius :math:`r` and the radial model
:math:`r_d(r) = r\,(1 + k_1 r^2 + k_2 r^4 + k_3 r^6)`, the lens covers the image without
folding when :math:`r_d` increases, :math:`r_d'(r) = 1 + 3k_1 r^2 + 5k_2 r^4 + 7k_3 r^6
> 0`, from the centre until :math:`r_d` reaches :math:`r_c`, the normalised (distorted)
radius of the image corner farthest from the principal point. The ideal radius
:math:`r^*` where it does must also be within a factor :data:`MAX_RADIAL_SCALE` of
:math:`r_c` (either way): beyond it the coefficients describe no lens the model fits
(``k1 = 1e6`` squeezes the whole image into a cone 100 times narrower). The tangential
terms :math:`p_1, p_2` are left out of this check (they shift points by
:math:`\approx 2|p| r^2`, a few px for real lenses).

Pixels in **OpenCV's convention** (pixel centres at integers), as the whole package.
"""

from __future__ import annotations

import numpy as np

from .errors import CalibrationError

#: Smallest and largest focal length over the image size along the same axis
#: (``fx / width``, ``fy / height``): 0.05 is a field of view of 169 deg across the
#: image (:math:`2\arctan(1/(2 \cdot 0.05))`), beyond what OpenCV's pinhole model with
#: five distortion terms describes; 100 is 0.57 deg, a long telephoto. A value outside
#: is a unit or parsing error (mm for px, a missing exponent).
FOCAL_OVER_SIZE = (0.05, 100.0)
#: Largest ``fy / fx`` (and ``fx / fy``). Sensor pixels are square to well under 1 %;
#: a 2:1 binning mode doubles one axis' pixel pitch. Beyond 2 the file swapped or
#: mistyped a focal length.
MAX_FOCAL_ASPECT = 2.0
#: Largest ratio (either way) between the ideal and the distorted normalised radius of
#: the image's farthest corner (module docstring). Lenses the five-coefficient model
#: fits stay well inside it (k1 -0.4, k2 0.2 at a corner radius of 1 give 1.2).
MAX_RADIAL_SCALE = 3.0
#: Samples of the radial mapping between 0 and ``MAX_RADIAL_SCALE * r_c``.
RADIAL_SAMPLES = 4000
#: Largest accepted distance of a mount's camera from its parent frame, m: a camera
#: on a flange or a hand sits within centimetres of it, on a long bracket within
#: tens of centimetres; 2 m is more than a robot's reach (a Franka's is 0.86 m).
MAX_MOUNT_TRANSLATION_M = 2.0
#: Parent frames a mount file may not name, and why.
REFUSED_MOUNT_PARENTS = {
    "world": "a camera fixed in the world is not a mounted eye: give the frame it rides on "
    "(the flange, a link, the free camera's body)",
    "target": "the target is what the camera looks at, not what carries it: give the "
    "frame the camera rides on (the flange, a link, the free camera's body)",
}


def check_intrinsics(
    K: np.ndarray,
    distortion: np.ndarray,
    image_size: tuple[int, int],
    principal_point_offset: float = 0.0,
) -> None:
    """Refuse a camera model no real camera has (module docstring).

    Args:
        K: 3x3 camera matrix, px, OpenCV's convention (finite, as
            :func:`~qp_servo.calibration.camera_matrix.check_camera_matrix` leaves it).
        distortion: (5,) ``(k1, k2, p1, p2, k3)``.
        image_size: ``(width, height)``, px.
        principal_point_offset: Added to the principal point in the messages, px (0.5
            to show a qp_servo file's own values).

    Raises:
        CalibrationError: A focal length outside :data:`FOCAL_OVER_SIZE` of the image
            size, an aspect beyond :data:`MAX_FOCAL_ASPECT`, a principal point outside
            the image, or a distortion that folds the image or scales its corner's
            radius beyond :data:`MAX_RADIAL_SCALE` (one line naming the value).
    """
    width, height = image_size
    fx, fy, cx, cy = float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2])
    low, high = FOCAL_OVER_SIZE
    for key, f, size in (("fx", fx, width), ("fy", fy, height)):
        if not low * size <= f <= high * size:
            raise CalibrationError(
                f"{key} {f:.6g} px is not a focal length for {width}x{height} images "
                f"(between {low:g} and {high:g} times the image size, "
                f"{low * size:g}-{high * size:g} px)"
            )
    aspect = fy / fx
    if not 1.0 / MAX_FOCAL_ASPECT <= aspect <= MAX_FOCAL_ASPECT:
        raise CalibrationError(
            f"fy/fx = {aspect:.4g} (fx {fx:.6g}, fy {fy:.6g} px): pixels are square to "
            f"within a factor {MAX_FOCAL_ASPECT:g}; check the focal lengths"
        )
    # OpenCV's convention: the image spans [-0.5, size - 0.5] px.
    if not (-0.5 <= cx <= width - 0.5 and -0.5 <= cy <= height - 0.5):
        shown = principal_point_offset
        raise CalibrationError(
            f"principal point ({cx + shown:.6g}, {cy + shown:.6g}) px is outside the "
            f"{width}x{height} image"
        )
    _check_radial(K, np.asarray(distortion, dtype=np.float64), image_size)


def corner_radius(K: np.ndarray, image_size: tuple[int, int]) -> float:
    """The normalised (distorted) radius of the image corner farthest from the
    principal point (OpenCV's convention: corners at -0.5 and size - 0.5 px)."""
    width, height = image_size
    u = np.array([-0.5, width - 0.5])
    v = np.array([-0.5, height - 0.5])
    x = (u - K[0, 2]) / K[0, 0]
    y = (v - K[1, 2]) / K[1, 1]
    return float(np.sqrt(np.max(x**2) + np.max(y**2)))


def _check_radial(K: np.ndarray, distortion: np.ndarray, image_size: tuple[int, int]) -> None:
    k1, k2, _, _, k3 = distortion
    listed = ", ".join(f"{v:g}" for v in distortion)
    if k1 == 0.0 and k2 == 0.0 and k3 == 0.0:
        return
    r_corner = corner_radius(K, image_size)
    r = np.linspace(0.0, MAX_RADIAL_SCALE * r_corner, RADIAL_SAMPLES + 1)
    r2 = r * r
    r_distorted = r * (1.0 + r2 * (k1 + r2 * (k2 + r2 * k3)))
    slope = 1.0 + r2 * (3.0 * k1 + r2 * (5.0 * k2 + 7.0 * k3 * r2))
    turns = np.flatnonzero(~(slope > 0.0))
    reaches = np.flatnonzero(r_distorted >= r_corner)
    turn = int(turns[0]) if len(turns) else None
    reach = int(reaches[0]) if len(reaches) else None
    if turn is not None and (reach is None or turn < reach):
        turn_px = float(K[0, 0]) * float(r_distorted[turn])
        corner_px = float(K[0, 0]) * r_corner
        raise CalibrationError(
            f"distortion [{listed}] folds the image: its radial mapping turns back at "
            f"{turn_px:.4g} px from the principal point, before the image corner "
            f"({corner_px:.4g} px)"
        )
    if reach is None:
        raise CalibrationError(
            f"distortion [{listed}] pulls the image corner in by more than a factor "
            f"{MAX_RADIAL_SCALE:g} (its ray lies beyond {MAX_RADIAL_SCALE:g} times its "
            "radius): no lens the five-coefficient model fits"
        )
    if r[reach] < r_corner / MAX_RADIAL_SCALE:
        raise CalibrationError(
            f"distortion [{listed}] pushes the image corner out by a factor "
            f"{r_corner / max(float(r[reach]), 1e-300):.3g} (more than "
            f"{MAX_RADIAL_SCALE:g}): no lens the five-coefficient model fits"
        )


def check_mount(parent: str, parent_T_camera: np.ndarray) -> None:
    """Refuse a mount no eye-in-hand camera has: a parent of
    :data:`REFUSED_MOUNT_PARENTS`, or the camera farther than
    :data:`MAX_MOUNT_TRANSLATION_M` from its parent.

    Raises:
        CalibrationError: One line naming the parent or the translation.
    """
    if parent in REFUSED_MOUNT_PARENTS:
        raise CalibrationError(f"parent {parent!r}: {REFUSED_MOUNT_PARENTS[parent]}")
    translation = parent_T_camera[:3, 3]
    largest = float(np.max(np.abs(translation)))
    # Scaled so that 1e200 m reads as such, not as an overflow to inf.
    distance = largest * float(np.linalg.norm(translation / largest)) if largest > 0 else 0.0
    if not distance <= MAX_MOUNT_TRANSLATION_M:
        raise CalibrationError(
            f"the camera is {distance:.4g} m from its parent {parent!r} (translation_m "
            f"{[float(f'{v:.4g}') for v in translation]}); a mount is within "
            f"{MAX_MOUNT_TRANSLATION_M:g} m of the frame that carries it"
        )
