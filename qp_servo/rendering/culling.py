r"""View-frustum culling of a MuJoCo scene before it is rendered.

``mjr_render`` transforms and lights every vertex of every geom in the scene, in view
or not; on a software renderer (Mesa llvmpipe) that is about 0.1 ms per primitive geom
at ``numslices=64``, whatever the image size. An eye-in-hand camera sees few of the
arm's geoms (none of the Puma's at ``home``), so most of that work draws nothing.
:func:`cull_geoms` marks the geoms that cannot reach the image as ``mjGEOM_NONE``,
which ``mjr_render`` skips; the image is unchanged (tested bit for bit on closed-loop
frames of every built-in arm).

A geom is culled when its bounding sphere (centre :math:`p`, radius :math:`r`, world
frame) lies wholly outside one side plane of the camera's view pyramid, grown by a
margin of :math:`m` pixels on each side of the image. In the optical frame
(:math:`+z` forward) the side planes pass through the optical centre :math:`c`; with
focal length :math:`f` and principal point :math:`(c_x, c_y)` their inward normals are

.. math::

    n_{u_{min}} = (f, 0, c_x - u_{min}),\quad n_{u_{max}} = (-f, 0, u_{max} - c_x),\quad
    n_{v_{min}} = (0, f, c_y - v_{min}),\quad n_{v_{max}} = (0, -f, v_{max} - c_y)

with :math:`u_{min} = v_{min} = -m`, :math:`u_{max} = W + m`, :math:`v_{max} = H + m`,
and the geom is outside when :math:`\hat n^T R^T (p - c) < -r` for one of them
(:math:`R` world-from-optical). The four half-spaces meet in the forward pyramid only,
so a geom behind the camera is culled too; the near and far clipping planes are not
used (not culling is always safe).

Culling is exact only when nothing outside the view can change a pixel in it: it is
skipped for a scene that draws shadows or reflections (a geom out of view can cast a
shadow, or be mirrored, into it), and for a camera that is no such pinhole (an
orthographic one, or one with a ``sensorsize``: :func:`camera_is_pinhole`). Geoms
whose extent is not known from their type (planes without size, height fields and
meshes without a bounding radius, lines, labels, flexes, skins) are never culled.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ..camera import CameraIntrinsics

#: Default margin (pixels) by which the culling pyramid exceeds the image on each side.
DEFAULT_MARGIN_PX = 16.0

_NONE = int(mujoco.mjtGeom.mjGEOM_NONE)
_SPHERE = int(mujoco.mjtGeom.mjGEOM_SPHERE)
_CAPSULE = int(mujoco.mjtGeom.mjGEOM_CAPSULE)
_ELLIPSOID = int(mujoco.mjtGeom.mjGEOM_ELLIPSOID)
_CYLINDER = int(mujoco.mjtGeom.mjGEOM_CYLINDER)
_BOX = int(mujoco.mjtGeom.mjGEOM_BOX)
_PLANE = int(mujoco.mjtGeom.mjGEOM_PLANE)
_BY_MODEL = (int(mujoco.mjtGeom.mjGEOM_MESH), int(mujoco.mjtGeom.mjGEOM_SDF))


def bounding_radius(geom: mujoco.MjvGeom) -> float | None:
    """Radius (m) of a sphere about ``geom.pos`` that contains the drawn geom, or None
    when its type does not tell (the geom is then never culled).

    ``geom.size`` is the scene's: (r, r, half-length) for a capsule or a cylinder,
    half-sizes for a box, semi-axes for an ellipsoid, half-extents for a plane.
    """
    kind = geom.type
    sx, sy, sz = (float(v) for v in geom.size)
    if kind == _SPHERE:
        return sx
    if kind == _CAPSULE:
        return sx + sz
    if kind == _ELLIPSOID:
        return max(sx, sy, sz)
    if kind == _CYLINDER:
        return math.hypot(sx, sz)
    if kind == _BOX:
        return math.sqrt(sx * sx + sy * sy + sz * sz)
    if kind == _PLANE:  # Size 0 along an axis: infinite.
        return math.hypot(sx, sy) if sx > 0 and sy > 0 else None
    if kind in _BY_MODEL:
        rbound = float(geom.modelrbound)
        return rbound if rbound > 0 else None
    return None


def camera_is_pinhole(model: mujoco.MjModel, camera_id: int) -> bool:
    """Whether MuJoCo draws the camera with the pinhole of
    :meth:`~qp_servo.camera.CameraIntrinsics.from_model` (perspective, ``fovy``,
    principal point at the image centre): not an orthographic camera, nor one with a
    ``sensorsize`` (whose focal length, principal point and aspect are its own). The
    culling pyramid is that pinhole's, so other cameras are not culled."""
    projection = getattr(model, "cam_projection", None)
    if projection is not None and int(projection[camera_id]) != 0:
        return False
    sensor = getattr(model, "cam_sensorsize", None)
    return sensor is None or not np.any(sensor[camera_id])


def culling_is_exact(model: mujoco.MjModel, scene: mujoco.MjvScene) -> bool:
    """Whether removing out-of-view geoms leaves the image unchanged: no shadow map
    and no reflective geom is drawn."""
    flags = scene.flags
    shadows = (
        flags[mujoco.mjtRndFlag.mjRND_SHADOW]
        and model.vis.quality.shadowsize > 0
        and any(scene.lights[i].castshadow for i in range(scene.nlight))
    )
    if shadows:
        return False
    if flags[mujoco.mjtRndFlag.mjRND_REFLECTION]:
        return not any(scene.geoms[i].reflectance > 0 for i in range(scene.ngeom))
    return True


def frustum_planes(
    rotation: np.ndarray,
    position: np.ndarray,
    intrinsics: CameraIntrinsics,
    margin_px: float = DEFAULT_MARGIN_PX,
) -> tuple[np.ndarray, np.ndarray]:
    """The view pyramid's four side planes in the world frame.

    Args:
        rotation: World-from-optical rotation (3, 3) of the camera.
        position: Optical centre (m, world frame).
        intrinsics: The rendered image's intrinsics.
        margin_px: How far (pixels) the pyramid reaches beyond each image edge.

    Returns:
        ``(normals, offsets)``: unit inward normals (4, 3) and offsets (4,) such that a
        world point ``p`` is inside the pyramid when ``normals @ p - offsets >= 0``
        (the signed distance, in metres, to each plane).
    """
    f, cx, cy = intrinsics.f, intrinsics.cx, intrinsics.cy
    u_min, v_min = -margin_px, -margin_px
    u_max, v_max = intrinsics.width + margin_px, intrinsics.height + margin_px
    optical = np.array(
        [
            [f, 0.0, cx - u_min],
            [-f, 0.0, u_max - cx],
            [0.0, f, cy - v_min],
            [0.0, -f, v_max - cy],
        ]
    )
    optical /= np.linalg.norm(optical, axis=1, keepdims=True)
    normals = optical @ np.asarray(rotation).T
    return normals, normals @ np.asarray(position)


def cull_geoms(
    scene: mujoco.MjvScene,
    rotation: np.ndarray,
    position: np.ndarray,
    intrinsics: CameraIntrinsics,
    margin_px: float = DEFAULT_MARGIN_PX,
) -> int:
    """Mark the scene's geoms wholly outside the view as ``mjGEOM_NONE``, in place.

    Call after ``mjv_updateScene`` and before ``mjr_render`` (the next update rebuilds
    the geoms). The caller checks :func:`culling_is_exact` first.

    Args:
        scene: The updated scene.
        rotation: World-from-optical rotation (3, 3) of the rendering camera.
        position: Its optical centre (m, world frame).
        intrinsics: The rendered image's intrinsics.
        margin_px: How far (pixels) the kept region reaches beyond each image edge.

    Returns:
        The number of geoms culled.
    """
    normals, offsets = frustum_planes(rotation, position, intrinsics, margin_px)
    geoms, count = scene.geoms, scene.ngeom
    centres = np.zeros((count, 3))
    radii = np.full(count, np.inf)  # Unknown extent: never outside.
    for i in range(count):
        geom = geoms[i]
        radius = bounding_radius(geom)
        if radius is not None:
            centres[i] = geom.pos
            radii[i] = radius
    # A small relative and absolute slack: the test must never cull a visible geom.
    outside = (centres @ normals.T - offsets).min(axis=1) < -(1.01 * radii + 1e-3)
    culled = np.flatnonzero(outside)
    for i in culled:
        geoms[i].type = _NONE
    return int(culled.size)
