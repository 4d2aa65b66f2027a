"""TODO."""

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
