"""The marker target kind: a square fiducial marker (AprilTag 36h11 or ArUco).

- :mod:`.geometry`: the marker frame and its corners' order;
- :mod:`.texture`: the marker's image, made by ``cv2.aruco``;
- :mod:`.detection`: :class:`MarkerDetection` and its noise model;
- :mod:`.detector`: :class:`MarkerDetector` (ArUco, then a sub-pixel edge fit);
- :mod:`.pose`: the marker's pose from its corners (``cv2.solvePnP``) and the
  angle-axis interaction matrix;
- :mod:`.descriptors`: ``points`` (IBVS), ``pose`` (PBVS), ``2.5d`` (Malis 1999),
  ``lines`` (:mod:`.lines`: the sides as image lines), on :mod:`.base_descriptor`;
- :mod:`.target`: :class:`MarkerTarget` (ground truth, recording shapes).
"""

from .descriptors import MARKER_DESCRIPTOR_NAMES, make_marker_descriptor
from .detection import MarkerDetection
from .detector import MarkerDetector, detect_marker
from .geometry import CORNER_NAMES, marker_corners
from .pose import estimate_marker_pose
from .target import MarkerTarget

__all__ = [
    "CORNER_NAMES",
    "MARKER_DESCRIPTOR_NAMES",
    "MarkerDetection",
    "MarkerDetector",
    "MarkerTarget",
    "detect_marker",
    "estimate_marker_pose",
    "make_marker_descriptor",
    "marker_corners",
]
