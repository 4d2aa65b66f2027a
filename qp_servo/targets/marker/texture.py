r"""Fiducial marker textures: the image a scene prints on its marker target.

The image is made by code, from :mod:`cv2.aruco`: the marker of a predefined
dictionary (:func:`marker_image`) surrounded by a white quiet zone, as printed tags
have (a detector finds the black square by its contrast with white around it). The
scenes' texture ``scenes/marker_apriltag36h11_0.png`` is committed, so that an MJCF
file loads by name like every other scene, *and* is reproducible: ``python -m
qp_servo.targets.marker.texture`` rewrites it with :func:`write_scene_texture`, and a test
checks that regenerating gives the same pixels.

Layout of a texture (square, ``pixels`` = the black square's side in texels):

- the black square has ``cells`` = marker bits + 2 border bits cells across (8 for
  AprilTag 36h11, 6 for ArUco 4x4), each ``pixels // cells`` texels wide, so every
  cell edge falls on a texel edge (``pixels`` must be a multiple of ``cells``);
- around it, :data:`QUIET_ZONE_CELLS` cells of white on every side.

The black square's side is the marker size of :mod:`.geometry` (its corners);
the textured face is ``(cells + 2 quiet_zone) / cells`` times bigger (1.25 for
AprilTag 36h11 with the default quiet zone). Row 0 of the image is the top of the
printed marker and column 0 its left, i.e. marker-frame :math:`x` runs along the
columns and :math:`y` along the rows.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ...exceptions import InvalidDescriptor, hint

#: The default dictionary: AprilTag 36h11 (587 ids, 8x8 cells with its border; large
#: Hamming distance, the usual choice for printed tags) where this OpenCV has it,
#: else ArUco 4x4_50.
DEFAULT_DICTIONARY = (
    "DICT_APRILTAG_36h11" if hasattr(cv2.aruco, "DICT_APRILTAG_36h11") else "DICT_4X4_50"
)
#: The default marker id.
DEFAULT_MARKER_ID = 0
#: Width of the white quiet zone around the black square, in marker cells (one cell:
#: 12.5 mm on a 0.10 m AprilTag 36h11, as on the AprilTag project's printouts).
QUIET_ZONE_CELLS = 1
#: Texels per marker cell of the scene texture: 32, so the 8-cell AprilTag is 256
#: texels across; at the closest distance the tests use (0.4 m, a 0.10 m marker spans
#: ~104 image pixels) a texel is under half an image pixel, so the texture never
#: shows its texels.
SCENE_CELL_PX = 32
#: The marker side in metres (black square's outer edge) of the shipped marker scenes.
SCENE_MARKER_SIZE = 0.10


def dictionary_constant(name: str) -> int:
    """The ``cv2.aruco.DICT_*`` constant of a dictionary name.

    ``name`` is the OpenCV constant name, with or without ``DICT_``, in any case:
    ``"DICT_APRILTAG_36h11"``, ``"apriltag_36h11"``, ``"DICT_4X4_50"``.

    Raises:
        InvalidDescriptor: If OpenCV has no such predefined dictionary.
    """
    if not isinstance(name, str) or not name:
        raise InvalidDescriptor(f"marker dictionary must be a name, got {name!r}")
    key = name.upper()
    key = key if key.startswith("DICT_") else f"DICT_{key}"
    names = {n.upper(): n for n in dir(cv2.aruco) if n.startswith("DICT_")}
    if key not in names:
        raise InvalidDescriptor(
            f"unknown marker dictionary {name!r} (OpenCV's: {', '.join(sorted(names))})"
            + hint(key, names)
        )
    return int(getattr(cv2.aruco, names[key]))


def aruco_dictionary(name: str = DEFAULT_DICTIONARY) -> cv2.aruco.Dictionary:
    """The predefined :class:`cv2.aruco.Dictionary` of a name (see
    :func:`dictionary_constant`)."""
    return cv2.aruco.getPredefinedDictionary(dictionary_constant(name))


def dictionary_size(name: str = DEFAULT_DICTIONARY) -> int:
    """Number of markers (ids ``0 .. size - 1``) in a dictionary."""
    return int(aruco_dictionary(name).bytesList.shape[0])


def marker_cells(name: str = DEFAULT_DICTIONARY) -> int:
    """Cells across the black square: the marker's bits plus one border bit each side."""
    return int(aruco_dictionary(name).markerSize) + 2


def check_marker_id(name: str, marker_id: int) -> int:
    """``marker_id`` as an int, checked against the dictionary.

    Raises:
        InvalidDescriptor: If it is not an integer in ``0 .. size - 1``.
    """
    size = dictionary_size(name)
    if isinstance(marker_id, bool) or not isinstance(marker_id, int | np.integer):
        raise InvalidDescriptor(f"marker id must be an integer, got {marker_id!r}")
    if not 0 <= int(marker_id) < size:
        raise InvalidDescriptor(
            f"marker id {marker_id} out of range for {name} (ids 0..{size - 1})"
        )
    return int(marker_id)


def marker_image(
    dictionary: str = DEFAULT_DICTIONARY,
    marker_id: int = DEFAULT_MARKER_ID,
    pixels: int | None = None,
    quiet_zone: int = QUIET_ZONE_CELLS,
) -> np.ndarray:
    """The marker with its white quiet zone, a grey uint8 (N, N) image (0 black,
    255 white).

    Args:
        dictionary: Dictionary name (:func:`dictionary_constant`).
        marker_id: Id in that dictionary.
        pixels: Side of the black square in texels, a multiple of the cell count
            (default: :data:`SCENE_CELL_PX` per cell).
        quiet_zone: White border on each side, in cells (>= 0).

    Raises:
        InvalidDescriptor: Unknown dictionary or id out of range.
        ValueError: ``pixels`` not a positive multiple of the cells, or a negative
            ``quiet_zone``.
    """
    cells = marker_cells(dictionary)
    marker_id = check_marker_id(dictionary, marker_id)
    pixels = SCENE_CELL_PX * cells if pixels is None else pixels
    if isinstance(pixels, bool) or not isinstance(pixels, int | np.integer) or pixels <= 0:
        raise ValueError(f"pixels must be a positive integer, got {pixels!r}")
    if pixels % cells:
        raise ValueError(f"pixels must be a multiple of the {cells} cells of {dictionary}")
    if isinstance(quiet_zone, bool) or not isinstance(quiet_zone, int) or quiet_zone < 0:
        raise ValueError(f"quiet_zone must be an integer >= 0, got {quiet_zone!r}")
    marker = cv2.aruco.generateImageMarker(
        aruco_dictionary(dictionary), marker_id, int(pixels), borderBits=1
    )
    pad = quiet_zone * (int(pixels) // cells)
    return np.pad(marker, pad, constant_values=255)


def write_marker_texture(
    path: str | Path,
    dictionary: str = DEFAULT_DICTIONARY,
    marker_id: int = DEFAULT_MARKER_ID,
    pixels: int | None = None,
    quiet_zone: int = QUIET_ZONE_CELLS,
) -> Path:
    """Write :func:`marker_image` as a PNG file (grey, 8 bit) and return its path.

    Raises:
        InvalidDescriptor: Unknown dictionary or id out of range.
        ValueError: Bad ``pixels`` or ``quiet_zone`` (see :func:`marker_image`).
        OSError: If the file cannot be written.
    """
    image = marker_image(dictionary, marker_id, pixels, quiet_zone)
    path = Path(path)
    if not cv2.imwrite(str(path), image):
        raise OSError(f"cannot write the marker texture {path}")
    return path


def texture_name(dictionary: str = DEFAULT_DICTIONARY, marker_id: int = DEFAULT_MARKER_ID) -> str:
    """File name of a marker texture: ``marker_<dictionary>_<id>.png``, e.g.
    ``marker_apriltag36h11_0.png``."""
    short = dictionary.upper().removeprefix("DICT_").replace("_", "").lower()
    return f"marker_{short}_{marker_id}.png"


def write_scene_texture(folder: str | Path) -> Path:
    """(Re)write the shipped scenes' texture, AprilTag 36h11 id 0 with
    :data:`SCENE_CELL_PX` texels per cell, into ``folder``."""
    name = "DICT_APRILTAG_36h11"
    return write_marker_texture(Path(folder) / texture_name(name, 0), name, 0)


if __name__ == "__main__":  # pragma: no cover - the regeneration step, in a source tree.
    print(write_scene_texture(Path(__file__).resolve().parents[3] / "scenes"))
