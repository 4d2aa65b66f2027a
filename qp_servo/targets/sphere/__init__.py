"""The sphere target kind: a red sphere of known radius.

- :mod:`.geometry`: the exact image of a sphere (an ellipse) and its inverse;
- :mod:`.detection`: HSV segmentation, moments, the truncated-blob fit, the noise
  model (:class:`SphereDetection`, :func:`detect_sphere`, :class:`SphereDetector`);
- :mod:`.descriptors`: the paper's ``centroid``, ``line``, ``triangle`` and the exact
  ``sphere`` features (Fomena & Chaumette 2007);
- :mod:`.target`: :class:`SphereTarget` (ground truth, recording shapes).
"""

from .descriptors import DESCRIPTOR_NAMES, make_descriptor
from .detection import SphereDetection, SphereDetector, detect_sphere
from .geometry import Ellipse, sphere_from_ellipse, sphere_image
from .target import SphereTarget

__all__ = [
    "DESCRIPTOR_NAMES",
    "Ellipse",
    "SphereDetection",
    "SphereDetector",
    "SphereTarget",
    "detect_sphere",
    "make_descriptor",
    "sphere_from_ellipse",
    "sphere_image",
]
