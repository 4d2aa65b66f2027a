"""What the camera looks at: one package per target kind, behind one small protocol.

- :mod:`.base`: the protocol every kind implements: :class:`Target`,
  :class:`Detection`, :class:`Detector`, :class:`FeatureDescriptor`;
- :mod:`.registry`: the registered kinds and :func:`target_from_model`, which finds a
  scene's target among them;
- :mod:`.points`: the interaction matrix of an image point, shared by the kinds'
  point descriptors;
- :mod:`.sphere`: a sphere of known radius (HSV segmentation, the paper's descriptors
  and the exact sphere features);
- :mod:`.marker`: a square fiducial marker (cv2.aruco, corner points, PBVS, 2.5-D).

Adding a kind: a new package here with a :class:`Target` subclass (and its detection,
detector and descriptors), and one :func:`register` line below. The kind packages
import nothing from each other. A kind registered elsewhere (by a user's module, as
``tests/test_third_target_kind.py`` does) is registered in the process that calls
:func:`register`: worker processes (``compare``, sweeps) know it when the module that
registers it is imported there too, e.g. when the kind's module is the one that
defines the objects the workers unpickle.
"""

from .base import DESIRED_DEPTH_M, Detection, Detector, FeatureDescriptor, Target
from .marker import MarkerTarget
from .registry import (
    all_descriptor_names,
    check_descriptor_name,
    register,
    target_from_model,
    target_kind,
    target_kinds,
    unregister,
)
from .sphere import SphereTarget

# Asked in this order whether a scene declares them: a marker scene may also hold a
# sphere geom elsewhere, but a marker is declared explicitly.
register(MarkerTarget)
register(SphereTarget)

__all__ = [
    "DESIRED_DEPTH_M",
    "Detection",
    "Detector",
    "FeatureDescriptor",
    "MarkerTarget",
    "SphereTarget",
    "Target",
    "all_descriptor_names",
    "check_descriptor_name",
    "register",
    "target_from_model",
    "target_kind",
    "target_kinds",
    "unregister",
]
