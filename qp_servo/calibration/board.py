r"""The ChArUco calibration board: its geometry, its printable texture, its corners.

A ChArUco board is a chessboard of ``squares_x`` by ``squares_y`` squares whose white
squares hold ArUco markers (:class:`cv2.aruco.CharucoBoard`). The markers identify
each inner chessboard corner, so a partly visible or partly occluded board still gives
corners with known identities; the corners (saddle points) are located to a fraction
of a pixel.

**Board frame** (OpenCV's, shared by the object points, the texture and every
``camera_T_board``): origin at the outer top-left corner of the top-left square as the
texture shows it (margin excluded); :math:`x` to the right along the columns,
:math:`y` down along the rows, :math:`z = x \times y` *into* the board (away from a
viewer facing the printed side); metres. A camera facing the board thus has its
optical :math:`z` roughly along the board's :math:`z`.

**Corners.** The :math:`(n_x - 1)(n_y - 1)` inner corners, id :math:`k` at

.. math::

    X_k = s\,(1 + k \bmod (n_x - 1)), \quad Y_k = s\,(1 + \lfloor k / (n_x - 1) \rfloor),
    \quad Z_k = 0

with :math:`s` the square length: row-major from the top-left inner corner.

Boards with an even number of rows changed pattern in OpenCV 4.6
(:meth:`cv2.aruco.CharucoBoard.setLegacyPattern`); ``legacy_pattern=True`` reads boards
printed by older OpenCV or by calib.io. The default board has an odd number of rows,
which both patterns draw alike.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np

from .errors import CalibrationError

#: Default board: 12 x 9 squares of 20 mm (240 x 180 mm, A4 landscape with a margin;
#: 4:3 like the camera's image), 88 inner corners; markers of 15 mm from DICT_5X5_100
#: (54 of its 100; 5x5 bits keep a Hamming distance that rejects false ids). With 20
#: synthetic views at 640x480, it fixes the principal point to 0.16 px (OpenCV's
#: standard deviation) where a 7 x 5 board of 30 mm (24 corners) leaves 0.54 px.
#: 9 rows: odd, so the pre-4.6 and current OpenCV patterns are the same board.
DEFAULT_SQUARES = (12, 9)
DEFAULT_SQUARE_LENGTH_M = 0.020
DEFAULT_MARKER_LENGTH_M = 0.015
DEFAULT_DICTIONARY = "DICT_5X5_100"


def dictionary_constant(name: str) -> int:
    """The ``cv2.aruco.DICT_*`` constant of a dictionary name, with or without the
    ``DICT_`` prefix, in any case (``"DICT_5X5_100"``, ``"5x5_100"``,
    ``"apriltag_36h11"``), or :class:`CalibrationError` listing the names."""
    names = sorted(n for n in dir(cv2.aruco) if n.startswith("DICT_"))
    wanted = name.upper() if name.upper().startswith("DICT_") else "DICT_" + name.upper()
    for candidate in names:
        if candidate.upper() == wanted:
            return int(getattr(cv2.aruco, candidate))
    raise CalibrationError(f"unknown ArUco dictionary {name!r}; one of {', '.join(names)}")


@dataclass(frozen=True)
class CalibrationBoard:
    """A ChArUco board's description; frozen, comparable, cheap to copy.

    Attributes:
        squares_x: Squares along the board's :math:`x` (columns), at least 3.
        squares_y: Squares along the board's :math:`y` (rows), at least 3.
        square_length_m: Side of a chessboard square, m.
        marker_length_m: Side of an ArUco marker (its black outer edge), m; smaller than
            the square so a white rim separates the marker from the black squares.
        dictionary: The ArUco dictionary name, e.g. ``"DICT_5X5_100"``.
        legacy_pattern: Draw and read the pre-4.6 pattern (matters only for an even
            ``squares_y``).

    Raises:
        CalibrationError: A dimension out of range, an unknown dictionary, or a
            dictionary with fewer markers than the board's white squares.
    """

    squares_x: int = DEFAULT_SQUARES[0]
    squares_y: int = DEFAULT_SQUARES[1]
    square_length_m: float = DEFAULT_SQUARE_LENGTH_M
    marker_length_m: float = DEFAULT_MARKER_LENGTH_M
    dictionary: str = DEFAULT_DICTIONARY
    legacy_pattern: bool = False

    def __post_init__(self) -> None:
        if self.squares_x < 3 or self.squares_y < 3:
            raise CalibrationError(
                f"a ChArUco board needs at least 3 x 3 squares, got "
                f"{self.squares_x} x {self.squares_y}"
            )
        if not 0.0 < self.marker_length_m < self.square_length_m:
            raise CalibrationError(
                f"marker_length_m must be in (0, square_length_m = {self.square_length_m}), "
                f"got {self.marker_length_m}"
            )
        markers = self.squares_x * self.squares_y // 2
        available = self.aruco_dictionary.bytesList.shape[0]
        if markers > available:
            raise CalibrationError(
                f"a {self.squares_x} x {self.squares_y} board needs {markers} markers; "
                f"{self.dictionary} has {available}"
            )

    @cached_property
    def aruco_dictionary(self) -> cv2.aruco.Dictionary:
        """The :class:`cv2.aruco.Dictionary` of :attr:`dictionary`."""
        return cv2.aruco.getPredefinedDictionary(dictionary_constant(self.dictionary))

    @cached_property
    def opencv(self) -> cv2.aruco.CharucoBoard:
        """The :class:`cv2.aruco.CharucoBoard` this describes (built once per board)."""
        board = cv2.aruco.CharucoBoard(
            (self.squares_x, self.squares_y),
            self.square_length_m,
            self.marker_length_m,
            self.aruco_dictionary,
        )
        board.setLegacyPattern(self.legacy_pattern)
        return board

    @property
    def corner_count(self) -> int:
        """Number of inner chessboard corners, :math:`(n_x - 1)(n_y - 1)`."""
        return (self.squares_x - 1) * (self.squares_y - 1)

    @property
    def size_m(self) -> tuple[float, float]:
        """The chessboard's width and height (along :math:`x`, :math:`y`), m."""
        return self.squares_x * self.square_length_m, self.squares_y * self.square_length_m

    def corner_points(self) -> np.ndarray:
        """The inner corners in the board frame, (N, 3) float64, m, row ``k`` = id ``k``
        (the formula of the module docstring; the same as OpenCV's
        ``getChessboardCorners``, in double precision)."""
        k = np.arange(self.corner_count)
        columns = self.squares_x - 1
        x = self.square_length_m * (1 + k % columns)
        y = self.square_length_m * (1 + k // columns)
        return np.column_stack([x, y, np.zeros_like(x)]).astype(np.float64)


@dataclass(frozen=True)
class BoardTexture:
    """A board's image with its white margin, and where the board frame lies on it.

    Attributes:
        image: uint8 (H, W) grey image, 0 black, 255 white; row 0 is the board's top
            (:math:`y = 0` side), column 0 its left (:math:`x = 0` side).
        pixels_per_square: Texels along a square's side.
        margin_px: White texels around the chessboard, on every side.
        square_length_m: The board's square length, m.
    """

    image: np.ndarray
    pixels_per_square: int
    margin_px: int
    square_length_m: float

    @property
    def texels_per_m(self) -> float:
        """Texels per metre of board."""
        return self.pixels_per_square / self.square_length_m

    @property
    def size_m(self) -> tuple[float, float]:
        """The physical width and height of the whole image, margin included, m: the
        size of the face to print, or of a MuJoCo plane to texture."""
        height, width = self.image.shape
        return width / self.texels_per_m, height / self.texels_per_m

    def texel_from_board(self) -> np.ndarray:
        r"""The 3x3 map from board-plane points :math:`(X, Y, 1)` (m) to texel
        coordinates in OpenCV's convention (texel centres at integers):
        :math:`u = \rho X + m - \tfrac12`, :math:`v = \rho Y + m - \tfrac12`, with
        :math:`\rho` = :attr:`texels_per_m` and :math:`m` = :attr:`margin_px` (the
        board's left edge is the left edge of texel column :math:`m`)."""
        rho, offset = self.texels_per_m, self.margin_px - 0.5
        return np.array([[rho, 0.0, offset], [0.0, rho, offset], [0.0, 0.0, 1.0]])


def board_image(
    board: CalibrationBoard, pixels_per_square: int = 100, margin_px: int | None = None
) -> BoardTexture:
    """The board drawn by :meth:`cv2.aruco.CharucoBoard.generateImage`, with a white
    margin: for a MuJoCo texture or for printing.

    Each square is exactly ``pixels_per_square`` texels (the image is
    ``squares * pixels_per_square + 2 margin_px`` across), so the board frame maps to
    texels by :meth:`BoardTexture.texel_from_board`. To print at the board's true size,
    print at ``pixels_per_square / (square_length_m / 0.0254)`` dpi.

    Args:
        board: The board.
        pixels_per_square: Texels per square side, at least 20 (so a 5x5-bit marker's
            cells are at least 2 texels).
        margin_px: White border, texels; default half a square, a quiet zone that keeps
            the outer markers detectable on any background.

    Raises:
        CalibrationError: ``pixels_per_square`` below 20 or a negative margin.
    """
    if pixels_per_square < 20:
        raise CalibrationError(f"pixels_per_square must be at least 20, got {pixels_per_square}")
    margin = pixels_per_square // 2 if margin_px is None else int(margin_px)
    if margin < 0:
        raise CalibrationError(f"margin_px must be >= 0, got {margin_px}")
    width = board.squares_x * pixels_per_square + 2 * margin
    height = board.squares_y * pixels_per_square + 2 * margin
    image = board.opencv.generateImage((width, height), marginSize=margin, borderBits=1)
    return BoardTexture(
        image=image,
        pixels_per_square=pixels_per_square,
        margin_px=margin,
        square_length_m=board.square_length_m,
    )
