"""Off-screen rendering of a scene: RGB and depth from one pass, segmentation ids, camera matrices.

Works headless through EGL (``MUJOCO_GL=egl``, set by ``import fetch_tidy``
unless already set). One GL context serves every camera and every size up to
the model's off-screen buffer.
"""

from __future__ import annotations

import importlib
import os
import sys
import weakref
from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt

from fetch_tidy import GL_BACKENDS
from fetch_tidy.errors import ConfigError, UnknownNameError

#: Renderers holding GL resources, released before the process forks (see :func:`_release_gl_before_fork`).
_LIVE: weakref.WeakSet[SceneRenderer] = weakref.WeakSet()


def gl_context_class(backend: str | None = None) -> Any:
    """The GL context class of ``backend`` (default ``$MUJOCO_GL``, else ``egl``).

    Chosen here rather than by ``mujoco.GLContext``, which is fixed when mujoco is
    first imported: code that imports mujoco before fetch_tidy still renders headless.
    """
    name = (backend or os.environ.get("MUJOCO_GL") or "egl").lower()
    if name not in GL_BACKENDS:
        raise ConfigError(f"MUJOCO_GL={name!r}; allowed: {', '.join(GL_BACKENDS)}")
    try:
        return importlib.import_module(f"mujoco.{name}").GLContext
    except (ImportError, RuntimeError, OSError, AttributeError) as exc:
        raise ConfigError(f"MUJOCO_GL={name!r}: its GL library cannot be loaded ({exc}); {_GL_HELP}") from None


#: What to do when a GL back-end does not work on this machine.
_GL_HELP = (
    "render headless through EGL (MUJOCO_GL=egl, Debian: apt-get install libegl1 libegl-mesa0 libopengl0 "
    "libgl1-mesa-dri) or install the back-end's library (osmesa: libosmesa6)"
)


class SceneRenderer:
    """Renders a model's cameras off-screen.

    Args:
        model: the compiled model.
        seg_class: per-geom class ids (ngeom,), used by :meth:`segmentation`.
        seg_instance: per-geom instance ids (ngeom,).
        max_geom: capacity of the visual scene.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        seg_class: npt.NDArray[np.int32] | None = None,
        seg_instance: npt.NDArray[np.int32] | None = None,
        max_geom: int = 2000,
    ) -> None:
        self._model = model
        self._max_w = int(model.vis.global_.offwidth)
        self._max_h = int(model.vis.global_.offheight)
        self._gl: Any = None
        self._ctx: mujoco.MjrContext | None = None
        self._scn = mujoco.MjvScene(model, maxgeom=max_geom)
        self._opt = mujoco.MjvOption()
        self._pert = mujoco.MjvPerturb()
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._cams = {model.camera(i).name: i for i in range(model.ncam)}
        n = model.ngeom
        self._seg_class = seg_class if seg_class is not None else np.zeros(n, np.int32)
        self._seg_instance = seg_instance if seg_instance is not None else np.zeros(n, np.int32)
        extent = model.stat.extent
        self._near = model.vis.map.znear * extent
        self._far = model.vis.map.zfar * extent
        self._closed = False
        self._ensure_gl()
        _LIVE.add(self)

    def _ensure_gl(self) -> None:
        """Create the GL context and MuJoCo's render context if there are none (first use, after a fork)."""
        if self._gl is None:
            context = gl_context_class()
            try:
                self._gl = context(self._max_w, self._max_h)
            except Exception as exc:  # noqa: BLE001 - each back-end fails in its own way (ctypes, GLError, ...)
                backend = os.environ.get("MUJOCO_GL", "egl")
                raise ConfigError(f"no {backend} GL context could be made ({exc}); {_GL_HELP}") from None
            self._gl.make_current()
            self._ctx = mujoco.MjrContext(self._model, mujoco.mjtFontScale.mjFONTSCALE_100)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._ctx)

    def release_gl(self) -> None:
        """Free the GL resources; the next render makes new ones."""
        if self._gl is not None:
            self._gl.make_current()
            if self._ctx is not None:
                self._ctx.free()
            self._gl.free()
            self._gl, self._ctx = None, None

    @property
    def cameras(self) -> tuple[str, ...]:
        """Names of the cameras that can be rendered."""
        return tuple(self._cams)

    def camera_id(self, camera: str) -> int:
        """Id of ``camera``; raise listing the camera names if unknown."""
        try:
            return self._cams[camera]
        except KeyError:
            raise UnknownNameError(f"unknown camera {camera!r}; cameras: {', '.join(self._cams)}") from None

    def _viewport(self, width: int, height: int) -> mujoco.MjrRect:
        if not (1 <= width <= self._max_w and 1 <= height <= self._max_h):
            raise ConfigError(
                f"render size {width}x{height} is outside 1x1 to {self._max_w}x{self._max_h} "
                "(the scene's off-screen buffer; raise max_render_size to render larger)"
            )
        return mujoco.MjrRect(0, 0, width, height)

    def _draw(self, data: mujoco.MjData, camera: str, width: int, height: int, segment: bool) -> mujoco.MjrRect:
        if self._closed:
            raise RuntimeError("renderer is closed")
        self._cam.fixedcamid = self.camera_id(camera)
        rect = self._viewport(width, height)
        self._ensure_gl()
        self._gl.make_current()
        mujoco.mjv_updateScene(
            self._model, data, self._opt, self._pert, self._cam, mujoco.mjtCatBit.mjCAT_ALL, self._scn
        )
        self._scn.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = segment
        self._scn.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = segment
        mujoco.mjr_render(rect, self._scn, self._ctx)
        return rect

    def render(
        self, data: mujoco.MjData, camera: str, width: int, height: int, depth: bool = False
    ) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.float32] | None]:
        """RGB (height, width, 3) uint8 and, if asked, depth (height, width) float32 metres, from one pass."""
        rect = self._draw(data, camera, width, height, segment=False)
        rgb = np.empty((height, width, 3), np.uint8)
        z = np.empty((height, width), np.float32) if depth else None
        mujoco.mjr_readPixels(rgb, z, rect, self._ctx)
        rgb = np.ascontiguousarray(rgb[::-1])
        if z is not None:
            z = np.ascontiguousarray(z[::-1])
            z = (self._near / (1.0 - z * (1.0 - self._near / self._far))).astype(np.float32)
        return rgb, z

    def segmentation(
        self, data: mujoco.MjData, camera: str, width: int, height: int
    ) -> tuple[npt.NDArray[np.int32], npt.NDArray[np.int32]]:
        """Per-pixel (class ids, instance ids), each (height, width) int32; see :mod:`fetch_tidy.scene.builder`."""
        rect = self._draw(data, camera, width, height, segment=True)
        rgb = np.empty((height, width, 3), np.uint8)
        mujoco.mjr_readPixels(rgb, None, rect, self._ctx)
        rgb = rgb[::-1].astype(np.int32)
        segid = rgb[..., 0] + (rgb[..., 1] << 8) + (rgb[..., 2] << 16) - 1
        ngeom = self._scn.ngeom
        geom_of = np.full(ngeom + 1, -1, np.int64)
        for i in range(ngeom):
            g = self._scn.geoms[i]
            if g.objtype == mujoco.mjtObj.mjOBJ_GEOM:
                geom_of[i] = g.objid
        segid = np.where((segid >= 0) & (segid < ngeom), segid, ngeom)
        gid = geom_of[segid]
        valid = gid >= 0
        cls = np.zeros((height, width), np.int32)
        inst = np.zeros((height, width), np.int32)
        cls[valid] = self._seg_class[gid[valid]]
        inst[valid] = self._seg_instance[gid[valid]]
        return cls, inst

    def close(self) -> None:
        """Free the GL context and its buffers; safe to call twice."""
        if not self._closed:
            self._closed = True
            self.release_gl()
            _LIVE.discard(self)

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown may have torn GL down already
            pass


def camera_intrinsics(model: mujoco.MjModel, camera_id: int, width: int, height: int) -> npt.NDArray[np.float64]:
    """Pinhole matrix K (3, 3) in pixels of a camera rendered at ``width`` x ``height`` (square pixels)."""
    fovy = np.deg2rad(model.cam_fovy[camera_id])
    f = 0.5 * height / np.tan(fovy / 2)
    return np.array([[f, 0.0, (width - 1) / 2], [0.0, f, (height - 1) / 2], [0.0, 0.0, 1.0]])


def camera_extrinsics(data: mujoco.MjData, camera_id: int) -> npt.NDArray[np.float64]:
    """World-to-camera transform (4, 4) in the OpenCV convention (x right, y down, z forward)."""
    rot = data.cam_xmat[camera_id].reshape(3, 3) @ np.diag([1.0, -1.0, -1.0])
    t = data.cam_xpos[camera_id]
    out = np.eye(4)
    out[:3, :3] = rot.T
    out[:3, 3] = -rot.T @ t
    return out


def _release_gl_before_fork() -> None:
    """Make ``fork`` safe after rendering: free every renderer's GL resources and end the EGL display.

    Mesa's software rasteriser keeps worker threads per display; a forked child has none of them and
    hangs on its first draw (``gymnasium.make_vec(..., "async")`` forks by default on Linux). With the
    display ended before the fork, parent and child each start a fresh one when they next render.
    """
    for renderer in list(_LIVE):
        try:
            renderer.release_gl()
        except Exception:  # noqa: BLE001 - a fork must not fail because a context could not be freed
            pass
    egl: Any = sys.modules.get("mujoco.egl")
    if egl is not None and getattr(egl, "EGL_DISPLAY", None) is not None:
        egl.EGL.eglTerminate(egl.EGL_DISPLAY)
        egl.EGL_DISPLAY = None
        egl.EGL.eglReleaseThread()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(before=_release_gl_before_fork)
