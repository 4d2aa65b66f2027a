r"""The calibration board in a scene: a ChArUco texture on a thin box, added by MjSpec.

:func:`board_model` loads a scene's MJCF file, deletes its target (so that only the
board is seen), and adds the board, facing the eye camera at its start pose, centred
on its optical axis at ``distance_m``: the board frame (origin at the chessboard's
outer top-left corner, :math:`x` along the columns, :math:`y` down the rows, :math:`z`
into the board; :mod:`qp_servo.calibration.board`) is then the optical frame's axes,
so the camera sees the board upright.

MuJoCo maps a 2-D texture once over a box's :math:`+z` face, with the image's first
row at the face's :math:`+y` edge (checked against the detected board pose:
``tests/test_acquisition.py``). The box's frame is therefore the board frame turned by
:math:`\operatorname{diag}(1, -1, -1)`, its centre at
:math:`(w/2, h/2, t/2)` in the board frame (:math:`w, h` the chessboard's size,
:math:`t` the thickness: the textured face is the board's plane :math:`z = 0`).
The material has no specular highlight, as a matte print.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..calibration.board import CalibrationBoard, board_image
from ..camera import optical_pose
from ..scene.contract import Scene, reset_to_home

#: Names of what :func:`add_board` adds.
BOARD_NAME = "calibration_board"
#: The board's thickness, m.
BOARD_THICKNESS_M = 0.003
#: Texels per square of the board's texture (MuJoCo filters it with mipmaps).
TEXELS_PER_SQUARE = 100
#: Default distance (m) from the eye camera to the board at the start pose.
DEFAULT_DISTANCE_M = 0.25
#: The board frame in the box's frame: axes diag(1, -1, -1).
BOX_FROM_BOARD = np.diag([1.0, -1.0, -1.0])


def add_board(spec: mujoco.MjSpec, board: CalibrationBoard, world_T_board: np.ndarray) -> None:
    """Add the board's texture, material and box to the world of ``spec``.

    Args:
        spec: The scene being edited.
        board: The board (its texture is :func:`~qp_servo.calibration.board.board_image`
            with a white margin of half a square).
        world_T_board: 4x4, the board frame to the world frame, m.
    """
    texture = board_image(board, TEXELS_PER_SQUARE)
    height, width = texture.image.shape
    added = spec.add_texture(
        name=BOARD_NAME, type=mujoco.mjtTexture.mjTEXTURE_2D, width=width, height=height, nchannel=3
    )
    added.data = np.repeat(texture.image[:, :, None], 3, axis=2).tobytes()
    material = spec.add_material(name=BOARD_NAME, specular=0.0, shininess=0.0, reflectance=0.0)
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = BOARD_NAME
    board_w, board_h = board.size_m
    centre = world_T_board[:3, :3] @ [board_w / 2, board_h / 2, BOARD_THICKNESS_M / 2]
    rotation = world_T_board[:3, :3] @ BOX_FROM_BOARD
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, rotation.ravel())
    face_w, face_h = texture.size_m
    spec.worldbody.add_geom(
        name=BOARD_NAME,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[face_w / 2, face_h / 2, BOARD_THICKNESS_M / 2],
        pos=world_T_board[:3, 3] + centre,
        quat=quat,
        material=BOARD_NAME,
        contype=0,
        conaffinity=0,
    )


def facing_board_pose(
    scene: Scene, board: CalibrationBoard, distance_m: float = DEFAULT_DISTANCE_M
) -> np.ndarray:
    """``world_T_board`` of a board facing the eye camera at the scene's start pose,
    centred on its optical axis ``distance_m`` ahead, upright in its image."""
    data = mujoco.MjData(scene.model)
    reset_to_home(scene.model, data)
    rotation, position = optical_pose(scene.model, data, scene.camera)
    board_w, board_h = board.size_m
    world_T_board = np.eye(4)
    world_T_board[:3, :3] = rotation
    world_T_board[:3, 3] = (
        position
        + distance_m * rotation[:, 2]
        - rotation
        @ [
            board_w / 2,
            board_h / 2,
            0.0,
        ]
    )
    return world_T_board


def board_model(
    scene: Scene, board: CalibrationBoard, distance_m: float = DEFAULT_DISTANCE_M
) -> tuple[mujoco.MjModel, np.ndarray]:
    """The scene's model without its target and with the board facing the camera.

    Returns:
        ``(model, world_T_board)``.
    """
    world_T_board = facing_board_pose(scene, board, distance_m)
    spec = mujoco.MjSpec.from_file(str(scene.path))
    spec.delete(spec.body(scene.target_body))
    add_board(spec, board, world_T_board)
    return spec.compile(), world_T_board
