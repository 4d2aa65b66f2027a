"""The simulated calibration acquisition: the ChArUco board in any scene, the arm (or
free camera) moved through varied views, the images and poses written as a calibration
folder (:mod:`qp_servo.calibration.dataset`), with the simulation's truth beside them.

- :mod:`.board_scene`: the board added to a scene by MjSpec;
- :mod:`.view_poses`: the views' board poses, and how much of the board each shows;
- :mod:`.collect`: :func:`collect_views`, the acquisition itself
  (``qp-servo calibrate collect``);
- :mod:`.truth`: a calibration's errors against the simulation's truth.
"""

from .board_scene import add_board, board_model, facing_board_pose
from .collect import TRUTH_INTRINSICS, TRUTH_MOUNT, Acquisition, collect_views, mount_frames
from .truth import intrinsics_errors, mount_error, undistortion_error
from .view_poses import ViewDistribution, propose_view, visible_fraction

__all__ = [
    "TRUTH_INTRINSICS",
    "TRUTH_MOUNT",
    "Acquisition",
    "ViewDistribution",
    "add_board",
    "board_model",
    "collect_views",
    "facing_board_pose",
    "intrinsics_errors",
    "mount_error",
    "mount_frames",
    "propose_view",
    "undistortion_error",
    "visible_fraction",
]
