r"""A camera mount applied to a model: the eye camera moved to where a calibration
says it is.

A mount file (:func:`qp_servo.calibration.load_mount`) gives the camera's optical
frame (x right, y down, z forward) in a parent frame, ``parent_T_camera``; the parent
is a site of the model (e.g. the arm's ``flange``) or a body. MuJoCo places a camera
in its body's frame and looks along its :math:`-z` with :math:`y` up, so the camera
becomes, in the body :math:`b` that holds the parent,

.. math::

    {}^b T_{cam} = {}^b T_{parent}\;{}^{parent}T_{optical}\;
    \begin{bmatrix} \operatorname{diag}(1, -1, -1) & 0 \\ 0 & 1 \end{bmatrix}

(:data:`~qp_servo.camera.MUJOCO_TO_OPTICAL`; for a site, :math:`{}^bT_{parent}` is the
site's placement in its body; for a body, the identity). :func:`mount_camera` edits a
:class:`mujoco.MjSpec` so: the law's private model (:meth:`qp_servo.scene.Scene.
kinematics`) carries the calibrated camera while the simulation keeps the MJCF's.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..calibration.files import MountRecord
from ..camera import MUJOCO_TO_OPTICAL
from ..exceptions import SceneError


def parent_placement(model: mujoco.MjModel, parent: str, scene: str) -> tuple[str, np.ndarray]:
    """The body holding the frame ``parent`` (a site, else a body) and the frame's 4x4
    pose in that body.

    Raises:
        SceneError: The model has no such site or body.
    """
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, parent)
    if site >= 0:
        placement = np.eye(4)
        rotation = np.empty(9)
        mujoco.mju_quat2Mat(rotation, model.site_quat[site])
        placement[:3, :3] = rotation.reshape(3, 3)
        placement[:3, 3] = model.site_pos[site]
        return model.body(int(model.site_bodyid[site])).name, placement
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, parent) >= 0:
        return parent, np.eye(4)
    raise SceneError(
        f"scene {scene}: the camera mount's parent {parent!r} is neither a site nor a body"
    )


def mount_camera(
    spec: mujoco.MjSpec, model: mujoco.MjModel, camera: str, mount: MountRecord, scene: str
) -> None:
    """Move ``camera`` of ``spec`` to ``mount`` (module docstring); ``model`` is
    ``spec``'s compiled model (it gives the parent's placement).

    Raises:
        SceneError: No such camera, or a parent that is neither a site nor a body.
    """
    old = spec.camera(camera)
    if old is None:
        raise SceneError(f"scene {scene}: no camera {camera!r} to mount")
    body, placement = parent_placement(model, mount.parent, scene)
    body_T_camera = placement @ mount.parent_T_camera
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, (body_T_camera[:3, :3] @ MUJOCO_TO_OPTICAL).ravel())
    fovy, resolution, mode = old.fovy, np.array(old.resolution), old.mode
    spec.delete(old)
    new = spec.body(body).add_camera(
        name=camera, pos=body_T_camera[:3, 3], quat=quat, fovy=fovy, mode=mode
    )
    new.resolution = resolution
