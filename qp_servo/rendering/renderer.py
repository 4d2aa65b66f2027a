"""Offscreen rendering of the eye-in-hand camera.

Rendering is headless by default: importing :mod:`qp_servo` sets ``MUJOCO_GL=egl``
(unless the user chose a backend already) *before* MuJoCo is imported, because MuJoCo
picks its OpenGL backend once, at its first import. ``MUJOCO_GL=osmesa`` (software,
slow) works where no EGL driver is available; ``glfw`` needs a display. If MuJoCo was
imported before :mod:`qp_servo` (as sorted imports do: ``import mujoco`` comes before
``import qp_servo``), the variable came too late and MuJoCo chose its default, GLFW,
which fails without a display. :class:`EyeRenderer` repairs that choice: when MuJoCo
loaded GLFW but ``MUJOCO_GL`` now names ``egl`` or ``osmesa``, it switches MuJoCo's
renderer to the named backend before creating its context (silently: importing mujoco
first is a supported order). (It cannot retry after a failure instead: once
``mjr_makeContext`` has failed, MuJoCo aborts the process on the next attempt.)

The tracking scene (``scenes/sphere_tracking.xml``) disables shadows
(``shadowsize="0"``) and multisampling (``offsamples="0"``) for speed. Without
multisampling every pixel is either wholly the sphere or wholly the background, so a
pixel belongs to the sphere's silhouette exactly when its centre does (OpenGL
rasterisation samples pixel centres), which matches the pixel-centre convention of
:mod:`qp_servo.camera`. MuJoCo draws a sphere as a mesh (``numslices=28``,
``numstacks=16`` by default), so its rendered silhouette is a polygon inscribed in the
exact one: about 0.8 % smaller in area (0.4 % in radius).
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Callable

import mujoco
import numpy as np

try:  # Where this MuJoCo keeps the GLContext its Renderer uses (it moved in 3.x).
    from mujoco.rendering.classic import gl_context as _GL_CONTEXT
except ImportError:  # pragma: no cover - older or other MuJoCo layouts.
    try:
        from mujoco import gl_context as _GL_CONTEXT
    except ImportError:
        _GL_CONTEXT = None

from ..camera import EYE_CAMERA, CameraIntrinsics, optical_pose
from ..exceptions import RenderingError, SceneError
from .culling import camera_is_pinhole, cull_geoms, culling_is_exact


def _gl_context_module():
    """MuJoCo's module holding the ``GLContext`` class its Renderer uses, or None."""
    return _GL_CONTEXT


def _backend_in_use() -> str:
    """Name of the OpenGL backend MuJoCo loaded (egl, osmesa, glfw), or "none"."""
    cls = getattr(_gl_context_module(), "GLContext", None)
    if cls is None:
        return "none"
    return str(getattr(cls, "__module__", "unknown")).rsplit(".", 1)[-1]


def _switch_backend(name: str) -> bool:
    """Make MuJoCo's Renderer create ``name`` (egl or osmesa) contexts from now on."""
    module = _gl_context_module()
    if module is None or name not in ("egl", "osmesa"):
        return False
    try:
        backend = importlib.import_module(f"mujoco.{name}")
    except Exception:  # Missing driver or PyOpenGL already bound to another platform.
        return False
    module.GLContext = backend.GLContext
    return True


def _create_renderer(
    model: mujoco.MjModel, width: int, height: int, make: Callable[..., mujoco.Renderer]
) -> mujoco.Renderer:
    """``make(model, height=, width=)`` (a ``mujoco.Renderer``), first repairing a backend
    chosen before MUJOCO_GL was set.

    The repair must come first: after a failed ``mjr_makeContext`` MuJoCo cannot
    create a context any more in the same process (a second try aborts it).
    """
    requested = os.environ.get("MUJOCO_GL")
    loaded = _backend_in_use()
    if requested in ("egl", "osmesa") and loaded == "glfw":  # GLFW: MuJoCo's default.
        _switch_backend(requested)  # The supported path (mujoco imported first): silent.
    try:
        return make(model, height=height, width=width)
    except Exception as exc:
        cause = str(exc).strip().splitlines()
        detail = f"{type(exc).__name__}: {cause[0]}" if cause else type(exc).__name__
    gl_text = repr(requested) if requested is not None else "unset"
    raise RenderingError(
        f"cannot create an offscreen OpenGL context (MUJOCO_GL={gl_text}, backend in "
        f"use: {_backend_in_use()}; {detail}); set MUJOCO_GL=egl or MUJOCO_GL=osmesa "
        "before importing mujoco"
    )


class EyeRenderer:
    """Renders RGB images from a named camera of a model (by default the eye camera).

    Wraps :class:`mujoco.Renderer`. The image size defaults to the camera's own
    ``resolution`` in the MJCF (640x480 for ``eye``). The renderer's offscreen buffer
    is exactly the image size, whatever the model's ``offwidth``/``offheight`` (which
    are left as they were): a larger buffer costs time on every frame (on llvmpipe
    about 0.2 ms at 640x480 in a 1280x960 buffer: ``benchmarks/render_cost.py``) for the
    same image.

    Use as a context manager, or call :meth:`close` to free the OpenGL context::

        with EyeRenderer(model) as eye:
            rgb = eye.render(data)

    Args:
        model: The MuJoCo model.
        width: Image width in pixels (default: the camera's resolution).
        height: Image height in pixels (default: the camera's resolution).
        camera: Name of the camera to render.
        cull: Skip the geoms wholly outside the view (:mod:`qp_servo.rendering.culling`): the
            same image, without the vertex work of geoms that draw nothing. It is
            off by itself for a scene with shadows or reflections, and for an
            orthographic camera or one with a ``sensorsize``.
        make_renderer: What creates MuJoCo's renderer (``mujoco.Renderer``; a test may
            pass one that fails, to see the error a user would get).

    Raises:
        SceneError: If the camera is not in the model.
        GeometryError: If the image size is not positive.
        RenderingError: If MuJoCo cannot create an offscreen OpenGL context.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        width: int | None = None,
        height: int | None = None,
        camera: str = EYE_CAMERA,
        *,
        cull: bool = True,
        make_renderer: Callable[..., mujoco.Renderer] = mujoco.Renderer,
    ) -> None:
        self._renderer: mujoco.Renderer | None = None
        self.cull = bool(cull)
        #: Geoms culled in the last rendered frame.
        self.culled = 0
        self.model = model
        self.camera = camera
        self._camera_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if self._camera_id < 0:
            raise SceneError(f"camera {camera!r} not found in the model")
        self.cull = self.cull and camera_is_pinhole(model, self._camera_id)
        #: Pinhole intrinsics of the rendered images (pixels).
        self.intrinsics = CameraIntrinsics.from_model(model, camera, width, height)
        self.width = self.intrinsics.width
        self.height = self.intrinsics.height

        # MuJoCo sizes the context's buffer from the model when it creates it (so this
        # constructor must not run while another thread creates a renderer of the
        # same model).
        vis = model.vis.global_
        saved = int(vis.offwidth), int(vis.offheight)
        vis.offwidth, vis.offheight = self.width, self.height
        try:
            self._renderer = _create_renderer(model, self.width, self.height, make_renderer)
        finally:
            vis.offwidth, vis.offheight = saved

    @property
    def shape(self) -> tuple[int, int, int]:
        """Shape ``(height, width, 3)`` of the rendered images."""
        return (self.height, self.width, 3)

    @property
    def scene(self) -> mujoco.MjvScene:
        """The scene of the last rendered frame (its geoms as drawn: culled ones are
        ``mjGEOM_NONE``)."""
        if self._renderer is None:
            raise RuntimeError("EyeRenderer.scene read after close()")
        return self._renderer.scene

    @property
    def closed(self) -> bool:
        return self._renderer is None

    def render(
        self, data: mujoco.MjData, *, out: np.ndarray | None = None, camlight: bool = True
    ) -> np.ndarray:
        """Render the camera's view of ``data`` as an RGB image.

        ``data`` must hold the positions of a forward pass (after ``mj_forward``,
        ``mj_step`` or at least ``mj_kinematics``). Camera and light poses are
        refreshed from the body poses with ``mj_camlight`` first, so that a ``data``
        after ``mj_kinematics`` alone renders from the right viewpoint (that call
        only rewrites ``data.cam_*`` and ``data.light_*``, to the values a forward
        pass gives).

        Args:
            data: The simulation state to draw.
            out: Optional ``(height, width, 3)`` uint8 C-contiguous array to render
                into, to avoid an allocation per frame.
            camlight: Refresh the camera and light poses first (``mj_camlight``); a
                caller that just ran it (the closed loop does) passes False.

        Returns:
            A ``(height, width, 3)`` uint8 RGB array, row 0 at the top of the image.
            Without ``out`` it is a new array owned by the caller (never reused by a
            later call); with ``out`` it is ``out`` itself, overwritten.
        """
        if self._renderer is None:
            raise RuntimeError("EyeRenderer.render called after close()")
        if out is not None and (
            out.shape != self.shape or out.dtype != np.uint8 or not out.flags.c_contiguous
        ):
            raise ValueError(
                f"out must be a C-contiguous uint8 array of shape {self.shape}, "
                f"got {out.dtype} {out.shape}"
            )
        if camlight:
            mujoco.mj_camlight(self.model, data)
        renderer = self._renderer
        renderer.update_scene(data, camera=self._camera_id)
        self.culled = 0
        if self.cull and culling_is_exact(self.model, renderer.scene):
            rotation, position = optical_pose(self.model, data, self._camera_id)
            self.culled = cull_geoms(renderer.scene, rotation, position, self.intrinsics)
        return renderer.render(out=out)

    def close(self) -> None:
        """Free the OpenGL context. Safe to call more than once."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> EyeRenderer:
        return self

    def __exit__(self, exc_type, exc_value, traceback) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # pragma: no cover - interpreter shutdown.
            pass

    def __repr__(self) -> str:
        state = "closed" if self.closed else "open"
        return f"EyeRenderer(camera={self.camera!r}, {self.width}x{self.height}, {state})"
