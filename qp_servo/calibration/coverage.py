"""How much of the image a calibration's views cover with board corners.

The distortion is fixed by corners near the image's edges and corners: a polynomial
fitted where no corner was seen extrapolates, and the undistortion there (and next
to it, inside the central 80 % of the image) can be off by tenths of a pixel.
:func:`image_coverage` divides the image into a :data:`COVERAGE_GRID` grid of cells
and marks the cells holding at least one detected corner of any view. With a 10 x 10
grid the four corner cells are exactly the image's corners outside its central 80 %
in both directions (10 % of the width and of the height each).

Pixels in **OpenCV's convention** (pixel centres at integers), as the whole package.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: Cells across and down the image.
COVERAGE_GRID = (10, 10)
#: The image's corner cells by name: (column, row) with -1 for the last.
CORNER_CELLS = {
    "top-left": (0, 0),
    "top-right": (-1, 0),
    "bottom-left": (0, -1),
    "bottom-right": (-1, -1),
}


@dataclass(frozen=True)
class Coverage:
    """The image cells the views' corners fall in.

    Attributes:
        cells: (rows, columns) bool, True where at least one corner was seen.
        image_size: ``(width, height)``, px.
    """

    cells: np.ndarray
    image_size: tuple[int, int]

    @property
    def fraction(self) -> float:
        """The share of the cells covered, in [0, 1]."""
        return float(self.cells.mean())

    @property
    def uncovered_corners(self) -> tuple[str, ...]:
        """The names of the image's corner cells no corner fell in."""
        return tuple(name for name, (c, r) in CORNER_CELLS.items() if not self.cells[r, c])

    def summary(self) -> str:
        """One line: the covered share and the corners left uncovered."""
        rows, columns = self.cells.shape
        corners = 4 - len(self.uncovered_corners)
        line = (
            f"image coverage: {int(self.cells.sum())} of {rows * columns} cells "
            f"({100 * self.fraction:.0f} %) of a {columns} x {rows} grid hold a corner; "
            f"image corners {corners} of 4"
        )
        if self.uncovered_corners:
            line += f" (uncovered: {', '.join(self.uncovered_corners)})"
        return line

    def corner_warning(self) -> str | None:
        """A warning when an image corner is uncovered, else None."""
        if not self.uncovered_corners:
            return None
        columns, rows = self.cells.shape[1], self.cells.shape[0]
        width, height = self.image_size
        names = self.uncovered_corners
        return (
            f"no board corner in the image's {', '.join(names)} corner"
            f"{'s' if len(names) > 1 else ''} ({width / columns:.0f} x "
            f"{height / rows:.0f} px{' each' if len(names) > 1 else ''}): the distortion "
            "there is extrapolated; add "
            "views with the board reaching "
            f"{'those corners' if len(names) > 1 else 'that corner'}"
        )


def image_coverage(
    points: Sequence[np.ndarray],
    image_size: tuple[int, int],
    grid: tuple[int, int] = COVERAGE_GRID,
) -> Coverage:
    """The cells of a ``grid`` (columns, rows) over the image holding at least one of
    ``points`` (each (N, 2), px, OpenCV's convention; points outside the image are
    ignored)."""
    width, height = image_size
    columns, rows = grid
    cells = np.zeros((rows, columns), dtype=bool)
    for array in points:
        p = np.asarray(array, dtype=np.float64).reshape(-1, 2) + 0.5  # Corner origin.
        inside = (p[:, 0] >= 0) & (p[:, 0] < width) & (p[:, 1] >= 0) & (p[:, 1] < height)
        p = p[inside]
        column = np.minimum((p[:, 0] * columns / width).astype(int), columns - 1)
        row = np.minimum((p[:, 1] * rows / height).astype(int), rows - 1)
        cells[row, column] = True
    return Coverage(cells=cells, image_size=(int(width), int(height)))
