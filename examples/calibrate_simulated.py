"""Camera calibration in simulation: ChArUco views through a distorted lens, the
intrinsics with their distortion, then the hand-eye mount, checked against the truth.

The same three steps as ``qp-servo calibrate collect | intrinsics | hand-eye``; on a
real arm the folder holds your camera's images and the flange poses (docs/calibration.md).

Run: python examples/calibrate_simulated.py  (prints the reprojection RMS and the errors
against the truth)
"""

import tempfile

import qp_servo as qs
from qp_servo.acquisition import collect_views, intrinsics_errors, mount_error
from qp_servo.calibration import (
    CalibrationBoard,
    IntrinsicsRecord,
    folder_hand_eye,
    folder_intrinsics,
)

scene = qs.load_scene("fr3_sphere")  # The FR3 with its eye camera on the flange.
board = CalibrationBoard()  # 12 x 9 squares of 20 mm, DICT_5X5_100 markers.
distortion = (-0.25, 0.08, 0.001, -0.0005)  # k1, k2, p1, p2: a barrel lens.

with tempfile.TemporaryDirectory() as folder:
    # 1. Collect: the board in the scene, the arm through 12 views, images + poses.json.
    views = collect_views(scene, 12, folder, distortion=distortion, seed=0, board=board)
    print(f"{len(views.images)} views of the board ({views.attempts} poses drawn)")

    # 2. Intrinsics and distortion from the images alone (K in OpenCV's convention).
    found = folder_intrinsics(folder, board)
    result = found.result
    record = IntrinsicsRecord(result.K, result.distortion, result.image_size, result.rms_px)
    lens = qs.Lens.from_record(record)  # qp_servo's pixel convention, as the laws use.
    print(f"intrinsics: reprojection RMS {result.rms_px:.3f} px over {result.corner_count} corners")
    errors = intrinsics_errors(lens, views.lens)
    print(
        f"  errors against the truth: fx {errors['fx_error_pct']:+.3f} %, "
        f"fy {errors['fy_error_pct']:+.3f} %, cx {errors['cx_error_px']:+.2f} px, "
        f"cy {errors['cy_error_px']:+.2f} px, undistortion {errors['undistortion_error_px']:.3f} px"
    )

    # 3. Hand-eye: board poses through those intrinsics, paired with the flange poses.
    hand_eye = folder_hand_eye(folder, result.K, result.distortion, result.image_size, board)
    mount = hand_eye.result
    mm, deg = mount_error(mount.flange_T_camera, views.parent_T_camera)
    print(
        f"hand-eye ({mount.method}, {len(hand_eye.used)} views): mount error against the "
        f"truth {mm:.2f} mm, {deg:.3f} deg"
    )
