r"""A square fiducial marker's frame and its corners, in the one order every part of
qp_servo uses.

Marker frame: origin at the marker's centre, :math:`x` to its right and :math:`y`
towards its bottom as printed, :math:`z` into the marker (away from a camera that faces
it). A camera facing the marker upright at distance :math:`Z^*` therefore has the
identity rotation to it, and the marker centre at :math:`(0, 0, Z^*)` in the optical
frame (x right, y down, z forward).

Corners (ArUco's order): top-left, top-right, bottom-right, bottom-left as printed, i.e.
in the marker frame :math:`(-a, -a)`, :math:`(a, -a)`, :math:`(a, a)`, :math:`(-a, a)`
with :math:`a` = half the side.
"""

from __future__ import annotations

import numpy as np

from ...exceptions import InvalidDescriptor

#: Corner names in the fixed order.
CORNER_NAMES: tuple[str, ...] = ("top_left", "top_right", "bottom_right", "bottom_left")


def marker_corners(size: float) -> np.ndarray:
    """The four corners (4, 3) in the marker frame, metres, in :data:`CORNER_NAMES`
    order, for a marker of side ``size`` (m, the black square's outer edge).

    Raises:
        InvalidDescriptor: If ``size`` is not a positive number.
    """
    if not size > 0.0:
        raise InvalidDescriptor(f"marker size must be positive, got {size}")
    a = 0.5 * float(size)
    return np.array([[-a, -a, 0.0], [a, -a, 0.0], [a, a, 0.0], [-a, a, 0.0]])
