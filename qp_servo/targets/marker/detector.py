r"""Detecting a square fiducial marker (AprilTag / ArUco) in an RGB image.

Pipeline of :class:`MarkerDetector` (and :func:`detect_marker`):

1. **Detection** with :class:`cv2.aruco.ArucoDetector` on the grey image: candidate
   quads, their bits read and matched to the dictionary; the wanted id is kept (the
   largest if it appears twice). ArUco reports the corners in the fixed order of
   :mod:`.geometry` (top-left, top-right, bottom-right, bottom-left as printed),
   whatever the marker's in-plane rotation. Its own sub-pixel refinement
   (``CORNER_REFINE_SUBPIX``) gives the starting corners.
2. **Edge refinement** (ours): the corners of a square are the intersections of its
   four straight sides, and a side is a long black-to-white edge (the black border
   against the white quiet zone), so it is measured far better than a corner alone.
   For each side, :data:`EDGE_SAMPLES` intensity profiles are taken across it
   (bilinear interpolation, :data:`PROFILE_STEP` px apart, over
   :data:`PROFILE_FRACTION` of a cell each way so they stay on the black border cell
   and the white quiet zone), each profile gives the point where the intensity crosses
   half-way between its black and white ends (a symmetric blur, as texture filtering
   and pixel integration are, leaves that point on the edge), a total-least-squares
   line is fitted to those points, and adjacent lines are intersected. Two passes (the
   second re-centred on the first pass's lines); in the second, each side's line is
   then re-fitted to the pixels themselves (``edge_model``, below). A side
   with fewer than :data:`MIN_EDGE_POINTS` good profiles (contrast under
   :data:`MIN_EDGE_CONTRAST`, e.g. cut by the image border) keeps ArUco's corners for
   the whole marker.

   *Why the model fit*: the half-way crossing of interpolated samples is exact only
   if the edge's ramp spans the two samples around it (>= 2 px). The renders' ramp is
   narrower: MuJoCo samples the texture once per pixel centre with trilinear mipmap
   filtering, and at a level of detail ``L + f`` (``2**(L + f)`` texels per pixel,
   the cell edges on texel-block boundaries) a step becomes a mix of two linear ramps
   ``2**-f`` and ``2**(1 - f)`` px wide, weights ``1 - f`` and ``f`` (measured on
   the goal view of the textbook case, 4.9 texels per pixel, ``f`` = 0.3: the pixel
   values across an edge match that mix to ~1 grey level). With ramps under 1 px the
   crossing is biased by up to +-0.10 px, periodic in the edge's sub-pixel phase
   (zero at phases 0 and 0.5). On an oblique side the phase runs along the side and
   the line fit averages the bias away; on a side aligned with the pixel grid every
   profile has the same bias, and the textbook goal's sides are all aligned. Fitting
   that ramp mix (``f`` free) to the band's pixels removes it: on the goal view
   shifted by 0-1 px, errors +-0.04 px instead of +-0.10 px; 20 views within 5 mm (10 mm in
   depth) and 3 deg of the goal median 0.009 / max 0.042 px instead of 0.12 / 0.26 px. (The area
   under each profile, exact for pixel-integrated edges, leaves +-0.06 px at that
   ``f``; an error-function edge with a fitted width leaves +-0.17 px at ``f`` = 0.)
   The model is the renderer's: a camera's pixel-integrated edge is not a ramp mix,
   and on such images the fit may fall back to the crossing line
   (:data:`EDGE_FIT_MAX_RMS`) or leave a bias of its own.
3. **Coordinates**: OpenCV puts pixel centres at integer coordinates (a contour
   pixel ``(row i, col j)`` is the point ``(j, i)``); :mod:`qp_servo.camera` puts them
   at ``+0.5``. Corners are returned in ours (OpenCV's + 0.5; measured: with that
   offset the mean error against the exact projection is 0.000 px in u and v).
4. **Partial**: a corner within ``border_px`` (default :data:`DEFAULT_BORDER_PX`) of
   the image border sets :attr:`~.detection.MarkerDetection.partial`.

Measured on rendered views of ``scenes/free_camera_marker.xml`` (AprilTag 36h11,
0.10 m, 640x480, fovy 60 deg; distance 0.4-1.5 m, tilt up to 50 deg about a random
axis, any in-plane rotation, all corners 15 px inside the image), corner error
against the exact projection of :func:`.geometry.marker_corners` at the target
body's pose: over the 120 seeded views of tests/test_marker_vision.py median 0.005 px,
max 0.18 px (without the model fit: 0.014 / 0.15 px); over 3 x 200 views (seeds 11, 1,
2) median 0.005 px, p99 0.06-0.08 px, max 0.13-0.18 px (without: 0.013-0.015, p99
0.13-0.17, max 0.17-0.22 px); the largest errors on small, oblique markers, cells
~2-4 px across, where the model fit falls back to the crossing line.
The alternatives, on 60 such views: ArUco's corners unrefined median 0.65 / max
1.5 px; ``CORNER_REFINE_SUBPIX`` 0.37 / 1.5 px; ``cv2.cornerSubPix`` after detection
(window 3 or 5) 0.38-0.95 / 4.6-6.1 px (the window catches the marker's inner cells
on small markers); ``CORNER_REFINE_CONTOUR`` 0.71 / 1.3 px; ``CORNER_REFINE_APRILTAG``
0.6 / 0.9 px (and 2.7 ms). Time per 640x480 frame on one (busy) core: ~0.8 ms for
the ArUco detection, ~2.5 ms for the edge refinement, ~1.5 ms more for the model fit,
~5 ms in all (3.6 ms without the model fit, measured together).

The marker's side length, dictionary and id live in the scene file as MJCF
``<custom>`` elements (:func:`marker_size_from_model`, :meth:`MarkerDetector.from_model`).
"""

from __future__ import annotations

from functools import lru_cache

import cv2
import mujoco
import numpy as np

from ...exceptions import InvalidImage, SceneError
from .detection import MarkerDetection
from .texture import (
    DEFAULT_DICTIONARY,
    DEFAULT_MARKER_ID,
    aruco_dictionary,
    check_marker_id,
    marker_cells,
)

#: Margin in px: a corner closer than this to the image border makes a detection
#: ``partial``. 4 px: the edge profiles reach ~0.6 cell (2 px on the smallest markers
#: of the tests) past a corner's sides, and ArUco's own refinement window is 5 px.
DEFAULT_BORDER_PX = 4.0
#: Profiles per side, spread over the middle 76 % of the side (the ends, near the
#: corners, are left out: there the profile would cross the neighbouring side).
EDGE_SAMPLES = 24
#: Spacing of the samples along a profile, px.
PROFILE_STEP = 0.2
#: Half-length of a profile, in cells of the marker as seen across that side (at
#: least 1 px): 0.6 keeps it on the black border cell inside and the one-cell quiet
#: zone outside, with room for the first pass's ~1 px error. Measured on 300 views:
#: 0.45, 0.6 and 0.75 give the same p99 error (0.15-0.18 px) with side-wide levels;
#: with each profile's own end levels, 0.75 reached 2 px and 0.35 0.7 px.
PROFILE_FRACTION = 0.6
#: Half-width of that band, px (at most the profiles' half-length): the ramps are at
#: most 2 px wide, so 2 px holds the whole ramp and ~1 px of each plateau.
EDGE_BAND_PX = 2.0
#: Gauss-Newton iterations of the edge model (3-5 suffice; stops when the line moves
#: less than :data:`EDGE_FIT_TOLERANCE` px).
EDGE_FIT_ITERATIONS = 6
EDGE_FIT_TOLERANCE = 1e-3
#: Largest RMS residual of the edge model (in units of the side's contrast) for its
#: line to be used; above it (the band catches a neighbouring cell's edge on small
#: oblique markers, or the filtering is anisotropic) the crossing line is kept.
#: Measured: good fits 0.001-0.012, the mis-fits 0.04-0.15.
EDGE_FIT_MAX_RMS = 0.03
#: Minimum white-minus-black contrast of a side, grey levels (rendered: white ~150,
#: black ~5).
MIN_EDGE_CONTRAST = 20.0
#: Minimum number of good profiles for a side's line.
MIN_EDGE_POINTS = 6
#: Refinement passes.
REFINE_PASSES = 2
#: Largest move of a corner by the refinement, px (or one cell if larger); beyond it
#: ArUco's corners are kept. ArUco's own are up to ~2 px off on small oblique markers.
MAX_SHIFT_PX = 3.0
#: Names of the MJCF ``<custom>`` elements that describe a scene's marker.
CUSTOM_SIZE, CUSTOM_ID, CUSTOM_DICTIONARY = "marker_size", "marker_id", "marker_dictionary"


class MarkerDetector:
    """Finds one marker (a dictionary and an id) in images; callable on an image, so a
    closed loop can take it as its ``detector``.

    Args:
        dictionary: Dictionary name (see :func:`.texture.dictionary_constant`).
        marker_id: The id to report; other markers are ignored.
        border_px: Margin of the ``partial`` flag, px (>= 0).
        refine: Edge refinement (step 2 of the module docstring); ``False`` keeps
            ArUco's ``CORNER_REFINE_SUBPIX`` corners.
        edge_model: In the refinement's last pass, fit the rendered edge's model
            (:func:`_trilinear_edge`) to the pixels around each side; ``False`` keeps
            the half-way crossing lines (the better choice on images not rendered
            with trilinear texture filtering, and 1.5 ms faster).

    Raises:
        InvalidDescriptor: Unknown dictionary or id out of range.
        ValueError: Negative or non-finite ``border_px``.
    """

    def __init__(
        self,
        dictionary: str = DEFAULT_DICTIONARY,
        marker_id: int = DEFAULT_MARKER_ID,
        *,
        border_px: float = DEFAULT_BORDER_PX,
        refine: bool = True,
        edge_model: bool = True,
    ) -> None:
        self.marker_id = check_marker_id(dictionary, marker_id)
        border = float(border_px)
        if not np.isfinite(border) or border < 0.0:
            raise ValueError(f"border_px must be a finite number >= 0, got {border_px!r}")
        self.dictionary = dictionary
        self.border_px = border
        self.refine = bool(refine)
        self.edge_model = bool(edge_model)
        self.cells = marker_cells(dictionary)
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        # Keep candidates near the border (OpenCV drops them within 3 px): they are
        # reported, flagged partial, rather than lost.
        params.minDistanceToBorder = 1
        self._detector = cv2.aruco.ArucoDetector(aruco_dictionary(dictionary), params)

    @classmethod
    def from_model(cls, model: mujoco.MjModel, **kwargs) -> MarkerDetector:
        """The detector of a scene's marker: dictionary and id from the custom text
        ``marker_dictionary`` and numeric ``marker_id`` (defaults where absent)."""
        dictionary = DEFAULT_DICTIONARY
        tid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXT, CUSTOM_DICTIONARY)
        if tid >= 0:
            start, length = int(model.text_adr[tid]), int(model.text_size[tid])
            raw = bytes(model.text_data[start : start + length])
            dictionary = raw.split(b"\x00", 1)[0].decode()
        marker_id = DEFAULT_MARKER_ID
        nid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, CUSTOM_ID)
        if nid >= 0:
            marker_id = int(round(float(model.numeric(nid).data[0])))
        return cls(dictionary, marker_id, **kwargs)

    def __call__(self, image: np.ndarray) -> MarkerDetection | None:
        return self.detect(image)

    def reset(self) -> None:
        """Nothing to forget: every frame is searched whole."""

    def detect(self, image: np.ndarray) -> MarkerDetection | None:
        """The marker in an RGB uint8 (H, W, 3) or grey uint8 (H, W) image, or None.

        Raises:
            InvalidImage: Not a non-empty uint8 RGB or grey array.
        """
        gray = _gray(image)
        corners, ids, _ = self._detector.detectMarkers(gray)
        if ids is None:
            return None
        found = [
            c[0].astype(float)
            for c, i in zip(corners, ids.ravel(), strict=True)
            if i == self.marker_id
        ]
        if not found:
            return None
        quad = max(found, key=lambda q: cv2.arcLength(q.astype(np.float32), True))
        if self.refine:
            refined = refine_corners(gray, quad, self.cells, self.edge_model)
            if refined is not None:
                quad = refined
        quad = quad + 0.5  # OpenCV's pixel centres are integers, ours at +0.5.
        height, width = gray.shape
        b = self.border_px
        partial = bool(
            np.any(quad < b) or np.any(quad[:, 0] > width - b) or np.any(quad[:, 1] > height - b)
        )
        quad.setflags(write=False)
        return MarkerDetection(marker_id=self.marker_id, corners=quad, partial=partial)

    def __repr__(self) -> str:
        return (
            f"MarkerDetector({self.dictionary!r}, {self.marker_id}, "
            f"border_px={self.border_px:g}, refine={self.refine}, edge_model={self.edge_model})"
        )


@lru_cache(maxsize=16)
def _cached_detector(dictionary: str, marker_id: int, border_px: float) -> MarkerDetector:
    return MarkerDetector(dictionary, marker_id, border_px=border_px)


def detect_marker(
    image: np.ndarray,
    dictionary: str = DEFAULT_DICTIONARY,
    marker_id: int = DEFAULT_MARKER_ID,
    border_px: float = DEFAULT_BORDER_PX,
) -> MarkerDetection | None:
    """Find a marker in an image (see the module docstring and :class:`MarkerDetector`,
    built once per argument set and reused).

    Returns:
        The detection, corners in :data:`.geometry.CORNER_NAMES` order in px
        (pixel-corner origin), or None if the marker is not found.

    Raises:
        InvalidDescriptor: Unknown dictionary or id out of range.
        InvalidImage: Not a non-empty uint8 RGB or grey array.
    """
    marker_id = check_marker_id(dictionary, marker_id)
    return _cached_detector(dictionary, marker_id, float(border_px)).detect(image)


def marker_size_from_model(model: mujoco.MjModel) -> float:
    """A scene's marker side in metres (the black square's outer edge): its MJCF
    ``<custom><numeric name="marker_size" data="..."/></custom>``.

    Raises:
        SceneError: If the model has no such numeric, or it is not positive.
    """
    nid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, CUSTOM_SIZE)
    if nid < 0:
        raise SceneError(f'the scene has no <custom><numeric name="{CUSTOM_SIZE}"/> element')
    size = float(model.numeric(nid).data[0])
    if not size > 0.0:
        raise SceneError(f"the scene's {CUSTOM_SIZE} must be positive, got {size}")
    return size


def refine_corners(
    gray: np.ndarray, corners: np.ndarray, cells: int, edge_model: bool = True
) -> np.ndarray | None:
    """Corners (4, 2) refined by fitting lines to the four sides (module docstring,
    step 2; ``edge_model``: as :class:`MarkerDetector`'s), in OpenCV's coordinates
    (pixel centres at integers); None if a side has
    too few good edge points or the result moved implausibly far (over a cell) from
    ``corners``."""
    g = gray  # uint8: every use mixes it with float64 (no copy of the frame per call).
    start = np.asarray(corners, dtype=float)
    quad = start
    for pass_ in range(REFINE_PASSES):
        model = edge_model and pass_ == REFINE_PASSES - 1
        lines = []
        lengths = np.linalg.norm(np.roll(quad, -1, axis=0) - quad, axis=1)
        centre = quad.mean(axis=0)
        for k in range(4):
            a, b = quad[k], quad[(k + 1) % 4]
            cell = min(lengths[k - 1], lengths[(k + 1) % 4]) / cells
            line = _fit_side(g, a, b, centre, cell, model)
            if line is None:
                return None
            lines.append(line)
        new = []
        for k in range(4):
            (p1, d1), (p2, d2) = lines[k - 1], lines[k]
            matrix = np.array([d1, -d2]).T
            if abs(np.linalg.det(matrix)) < 1e-6:
                return None
            t = np.linalg.solve(matrix, p2 - p1)
            new.append(p1 + t[0] * d1)
        quad = np.array(new)
    cell = float(np.min(np.linalg.norm(np.roll(start, -1, axis=0) - start, axis=1))) / cells
    if np.max(np.linalg.norm(quad - start, axis=1)) > max(cell, MAX_SHIFT_PX):
        return None
    return quad


def _fit_side(
    g: np.ndarray, a: np.ndarray, b: np.ndarray, centre: np.ndarray, cell: float, model: bool
):
    """(point, unit direction) of the edge from corner ``a`` to ``b``, or None."""
    along = (b - a) / np.linalg.norm(b - a)
    normal = np.array([along[1], -along[0]])
    if normal @ (0.5 * (a + b) - centre) < 0.0:
        normal = -normal  # Outwards: profiles run from black (inside) to white.
    half = max(PROFILE_FRACTION * cell, 1.0)
    ts = np.arange(-half, half + 1e-9, PROFILE_STEP)
    base = a + np.linspace(0.12, 0.88, EDGE_SAMPLES)[:, None] * (b - a)
    points = base[:, None, :] + ts[None, :, None] * normal
    height, width = g.shape
    inside = np.all(
        (points[..., 0] >= 0.0)
        & (points[..., 0] <= width - 1)
        & (points[..., 1] >= 0.0)
        & (points[..., 1] <= height - 1),
        axis=1,
    )
    profiles = _bilinear(g, points[..., 0], points[..., 1])
    # Black and white levels of the whole side (5th and 95th percentiles of its
    # profiles): a profile's own ends may lie on a blurred neighbouring edge (a white
    # data cell inside, the background outside) when cells are ~2 px across.
    values = profiles[inside] if inside.any() else profiles
    lo, hi = np.percentile(values, (5, 95))  # One partition for both.
    level = np.full(EDGE_SAMPLES, 0.5 * (lo + hi))
    above = profiles >= level[:, None]
    rising = ~above[:, :-1] & above[:, 1:]
    distance = np.where(rising, np.abs(ts[:-1] + 0.5 * PROFILE_STEP), np.inf)
    j = np.argmin(distance, axis=1)
    rows = np.arange(EDGE_SAMPLES)
    good = inside & (hi - lo >= MIN_EDGE_CONTRAST) & np.isfinite(distance[rows, j])
    if np.count_nonzero(good) < MIN_EDGE_POINTS:
        return None
    rows, j = rows[good], j[good]
    p0, p1 = profiles[rows, j], profiles[rows, j + 1]
    frac = (level[rows] - p0) / (p1 - p0)
    edge = base[rows] + (ts[j] + frac * PROFILE_STEP)[:, None] * normal
    mean = edge.mean(axis=0)
    _, _, vt = np.linalg.svd(edge - mean)
    if not model:
        return mean, vt[0]
    return _fit_edge_model(g, a, b, mean, vt[0], normal, half, lo, hi)


def _fit_edge_model(g, a, b, point, direction, normal, half, lo, hi):
    """(point, direction) of the side from the edge model fitted to the pixels of a
    band around the line (point, direction) over the middle 76 % of the side: grey
    level ``lo + (hi - lo) * _trilinear_edge(s, f)``, ``s`` a pixel centre's signed
    distance to the line (outwards), by Gauss-Newton on the line's angle and offset
    and on ``f``. The input line if the band is too small or the model does not fit
    (:data:`EDGE_FIT_MAX_RMS`)."""
    if normal @ np.array([-direction[1], direction[0]]) < 0.0:
        direction = -direction
    n = np.array([-direction[1], direction[0]])  # Outwards, like ``normal``.
    width = min(EDGE_BAND_PX, half)
    corners = np.array([a, b])
    x0, y0 = np.floor(corners.min(axis=0) - width - 1).astype(int)
    x1, y1 = np.ceil(corners.max(axis=0) + width + 1).astype(int)
    height, w_img = g.shape
    x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, w_img - 1), min(y1, height - 1)
    if x1 <= x0 or y1 <= y0:
        return point, direction
    length = float(np.linalg.norm(b - a))
    mid = 0.5 * (a + b)
    t_mid = (mid - point) @ direction
    bands = ((direction, t_mid, 0.38 * length), (n, 0.0, width))
    xs, ys = _band_pixels(x0, y0, x1, y1, point, bands)
    pix = np.stack([xs, ys], axis=1).astype(float)
    along = (pix - point) @ direction
    s0 = (pix - point) @ n
    keep = (np.abs(along - t_mid) <= 0.38 * length) & (np.abs(s0) <= width)
    if np.count_nonzero(keep) < 3 * MIN_EDGE_POINTS:
        return point, direction
    values = (g[ys[keep], xs[keep]] - lo) / (hi - lo)
    pix = pix[keep] - mid
    angle = np.arctan2(n[1], n[0])
    offset = float((point - mid) @ n)
    f = 0.4
    for _ in range(EDGE_FIT_ITERATIONS):
        nn = np.array([np.cos(angle), np.sin(angle)])
        tt = np.array([-nn[1], nn[0]])
        sd = pix @ nn - offset
        model, slope = _trilinear_edge(sd, f)
        r = values - model
        h = 1e-3 if f < 0.5 else -1e-3
        dm_df = (_trilinear_edge(sd, f + h)[0] - model) / h
        jac = np.stack([slope * (pix @ tt), -slope, dm_df], axis=1)
        step, *_ = np.linalg.lstsq(jac, r, rcond=None)
        step[:2] = np.clip(step[:2], -0.2, 0.2)
        angle += step[0]
        offset += step[1]
        f = float(np.clip(f + np.clip(step[2], -0.3, 0.3), 0.0, 1.0))
        if np.max(np.abs(step[:2])) < EDGE_FIT_TOLERANCE:
            break
    nn = np.array([np.cos(angle), np.sin(angle)])
    rms = float(np.sqrt(np.mean((values - _trilinear_edge(pix @ nn - offset, f)[0]) ** 2)))
    if rms > EDGE_FIT_MAX_RMS:
        return point, direction
    return mid + offset * nn, np.array([-nn[1], nn[0]])


def _band_pixels(x0: int, y0: int, x1: int, y1: int, point: np.ndarray, bands) -> tuple:
    """The pixels (x, y) of the box ``[x0, x1] x [y0, y1]`` row by row (the order of
    ``np.meshgrid``'s raveled grid) that may lie in every band ``|(p - point) . v - c| <=
    r`` of ``bands`` ((v, c, r) each): each row's x interval of each band, widened by 1
    px, so that the caller's exact test keeps the same pixels as on the whole box, in
    the same order, at the cost of the band's pixels instead of the box's (a 45 deg side
    of 200 px: ~2 000 instead of ~40 000)."""
    rows = np.arange(y0, y1 + 1)
    lo = np.full(rows.shape, float(x0))
    hi = np.full(rows.shape, float(x1))
    for v, c, r in bands:
        # (x - px) v_x + (y - py) v_y - c = alpha x + beta, for each row y.
        alpha = float(v[0])
        beta = (rows - point[1]) * v[1] - point[0] * v[0] - c
        if abs(alpha) > 1e-9:
            e1, e2 = (-r - beta) / alpha, (r - beta) / alpha
            lo = np.maximum(lo, np.minimum(e1, e2) - 1.0)
            hi = np.minimum(hi, np.maximum(e1, e2) + 1.0)
        else:
            outside = np.abs(beta) > r + 1.0
            hi = np.where(outside, lo - 1.0, hi)
    lo, hi = np.ceil(lo), np.floor(hi)
    counts = np.maximum(hi - lo + 1.0, 0.0).astype(np.intp)
    total = int(counts.sum())
    first = np.cumsum(counts) - counts
    xs = np.repeat(lo.astype(np.intp), counts) + (np.arange(total) - np.repeat(first, counts))
    return xs, np.repeat(rows, counts)


def _bilinear(g: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``g`` interpolated at (x, y), OpenCV coordinates, clamped to the image."""
    height, width = g.shape
    x = np.clip(x, 0.0, width - 1.000001)
    y = np.clip(y, 0.0, height - 1.000001)
    x0, y0 = np.floor(x).astype(np.intp), np.floor(y).astype(np.intp)
    fx, fy = x - x0, y - y0
    top = g[y0, x0] * (1.0 - fx) + g[y0, x0 + 1] * fx
    bottom = g[y0 + 1, x0] * (1.0 - fx) + g[y0 + 1, x0 + 1] * fx
    return top * (1.0 - fy) + bottom * fy


def _gray(image: object) -> np.ndarray:
    if not isinstance(image, np.ndarray):
        raise InvalidImage(f"expected a uint8 numpy image, got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise InvalidImage(f"expected an image of dtype uint8, got {image.dtype}")
    if image.ndim == 3 and image.shape[2] == 3:
        gray = cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2GRAY)
    elif image.ndim == 2:
        gray = np.ascontiguousarray(image)
    else:
        raise InvalidImage(f"expected an RGB (H, W, 3) or grey (H, W) image, got {image.shape}")
    if gray.size == 0:
        raise InvalidImage(f"expected a non-empty image, got shape {image.shape}")
    return gray


def _trilinear_edge(s: np.ndarray, f: float) -> tuple[np.ndarray, np.ndarray]:
    """A step edge as trilinear texture filtering renders it at a level-of-detail
    fraction ``f``: ramps ``2**-f`` and ``2**(1 - f)`` px wide, weights ``1 - f`` and
    ``f``; (value, d value / d s) at signed distances ``s`` px."""
    w = 2.0 ** (-f)
    a = np.clip(0.5 + s / w, 0.0, 1.0)
    b = np.clip(0.5 + s / (2.0 * w), 0.0, 1.0)
    da = (np.abs(s) < 0.5 * w) / w
    db = (np.abs(s) < w) / (2.0 * w)
    return (1.0 - f) * a + f * b, (1.0 - f) * da + f * db
