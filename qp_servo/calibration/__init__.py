"""Camera calibration: intrinsics with lens distortion, and the hand-eye mount.

The pipeline, each step in its own module::

    board = CalibrationBoard()                      # board.py: a ChArUco board
    texture = board_image(board, 100)               # ... its printable texture
    detections = [detect_board(image, board) for image in images]     # detection.py
    intrinsics = calibrate_intrinsics(detections)   # intrinsics.py: K, distortion
    poses = [estimate_board_pose(d, intrinsics.K, intrinsics.distortion).camera_T_board
             for d in detections]                   # board_pose.py
    mount = calibrate_hand_eye(base_T_flange, poses)  # hand_eye.py: flange_T_camera
    save_intrinsics("eye.json", intrinsics.K, intrinsics.distortion,
                    intrinsics.image_size, intrinsics.rms_px)     # files.py
    save_mount("eye_mount.json", "flange", mount.flange_T_camera)

Or from a folder of images with ``poses.json`` (dataset.py), as ``qp-servo calibrate``
does: ``folder_intrinsics(folder, board)``, ``folder_hand_eye(folder, K, dist, size,
board)`` (folder.py).

Conventions: arrays only (``K`` 3x3, distortion ``(k1, k2, p1, p2, k3)``, poses 4x4
``a_T_b`` mapping frame *b* to frame *a*, m); the camera frame is the optical frame
(x right, y down, z forward). Every pixel coordinate and every ``K`` in memory is in
**OpenCV's convention** (pixel centres at integers); qp_servo's puts them at +0.5
(:mod:`~qp_servo.calibration.camera_matrix` converts; the intrinsics JSON file is in
qp_servo's). Refusals raise :class:`CalibrationError`. No module depends on the rest
of qp_servo except :mod:`qp_servo.exceptions`.
"""

from .board import BoardTexture, CalibrationBoard, board_image, dictionary_constant
from .board_pose import BoardPose, estimate_board_pose
from .camera_matrix import (
    PIXEL_CENTRE_OFFSET,
    camera_matrix,
    to_opencv_camera_matrix,
    to_opencv_pixels,
    to_opencv_principal_point,
    to_qp_servo_camera_matrix,
    to_qp_servo_pixels,
    to_qp_servo_principal_point,
)
from .dataset import (
    POSES_FILE,
    Poses,
    View,
    image_files,
    load_poses,
    read_image,
    save_poses,
    write_image,
)
from .detection import BoardDetection, detect_board
from .distortion import (
    DistortionMaps,
    apply_distortion_maps,
    distort_image,
    distort_points,
    distortion_maps,
    ideal_render_camera,
    undistort_points,
)
from .errors import CalibrationError
from .files import (
    IntrinsicsRecord,
    MountRecord,
    load_intrinsics,
    load_mount,
    load_opencv_yaml,
    save_intrinsics,
    save_mount,
    save_opencv_yaml,
)
from .folder import FolderHandEye, FolderIntrinsics, folder_hand_eye, folder_intrinsics
from .hand_eye import METHODS, HandEyeResult, MethodEstimate, calibrate_hand_eye
from .intrinsics import IntrinsicsResult, calibrate_intrinsics
from .synthetic import BoardRenderer, calibration_poses, hand_eye_poses

__all__ = [
    "METHODS",
    "PIXEL_CENTRE_OFFSET",
    "POSES_FILE",
    "FolderHandEye",
    "FolderIntrinsics",
    "Poses",
    "View",
    "folder_hand_eye",
    "folder_intrinsics",
    "image_files",
    "load_poses",
    "read_image",
    "save_poses",
    "write_image",
    "BoardDetection",
    "BoardPose",
    "BoardRenderer",
    "BoardTexture",
    "CalibrationBoard",
    "CalibrationError",
    "DistortionMaps",
    "HandEyeResult",
    "IntrinsicsRecord",
    "IntrinsicsResult",
    "MethodEstimate",
    "MountRecord",
    "apply_distortion_maps",
    "board_image",
    "calibrate_hand_eye",
    "calibrate_intrinsics",
    "calibration_poses",
    "camera_matrix",
    "detect_board",
    "dictionary_constant",
    "distort_image",
    "distort_points",
    "distortion_maps",
    "estimate_board_pose",
    "hand_eye_poses",
    "ideal_render_camera",
    "load_intrinsics",
    "load_mount",
    "load_opencv_yaml",
    "save_intrinsics",
    "save_mount",
    "save_opencv_yaml",
    "to_opencv_camera_matrix",
    "to_opencv_pixels",
    "to_opencv_principal_point",
    "to_qp_servo_camera_matrix",
    "to_qp_servo_pixels",
    "to_qp_servo_principal_point",
    "undistort_points",
]
