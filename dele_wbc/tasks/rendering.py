"""Offscreen rendering of a task scene's cameras: one renderer per image size, shadows off.

On the CPU (Mesa llvmpipe) shadows and reflections cost most of a frame, so the
views are rendered without them. Renderers hold a GL context: make one
:class:`SceneRenderer` per compiled model and ``close`` it before the model goes.

The GL backend is the caller's choice (``MUJOCO_GL``, read by mujoco's GL context
module when mujoco is imported). Where the caller chose none and there is no
display on Linux, the first renderer selects EGL (headless): it sets
``MUJOCO_GL=egl`` and has mujoco select its context again
(:func:`use_egl_if_headless`).
"""

from __future__ import annotations

import importlib
import os
import sys

import mujoco
import numpy as np

from ..errors import DeleWbcError

__all__ = ["SceneRenderer", "use_egl_if_headless"]

GL_CONTEXT_MODULE = "mujoco.rendering.classic.gl_context"
"""The module whose import reads ``MUJOCO_GL`` and picks ``GLContext``, which ``mujoco.Renderer`` uses."""


def use_egl_if_headless() -> bool:
    """Select EGL when ``MUJOCO_GL`` is unset and Linux has no display (``DISPLAY``,
    ``WAYLAND_DISPLAY``); return whether it did. Mujoco read the empty ``MUJOCO_GL``
    when it was imported and chose GLFW, which needs a display, so its GL context
    module is imported again to choose by the new value."""
    if "MUJOCO_GL" in os.environ or not sys.platform.startswith("linux"):
        return False
    if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return False
    os.environ["MUJOCO_GL"] = "egl"
    if GL_CONTEXT_MODULE in sys.modules:
        importlib.reload(sys.modules[GL_CONTEXT_MODULE])
    return True


class SceneRenderer:
    """Renders ``model``'s cameras from a ``data``; the renderers are made on first use per size."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}

    def _renderer(self, size: tuple[int, int]) -> mujoco.Renderer:
        if size not in self._renderers:
            use_egl_if_headless()
            try:
                renderer = mujoco.Renderer(self.model, height=size[0], width=size[1])
            except mujoco.FatalError as exc:
                raise DeleWbcError(
                    f"cannot render ({exc}); MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r}: without a "
                    "display set MUJOCO_GL=egl (or osmesa) before mujoco is imported"
                ) from exc
            self._renderers[size] = renderer
        return self._renderers[size]

    def render(self, data: mujoco.MjData, camera: str, size: tuple[int, int]) -> np.ndarray:
        """The view of ``camera`` (uint8 H x W x 3)."""
        renderer = self._renderer(size)
        renderer.update_scene(data, camera=camera)
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0  # most of a frame on llvmpipe
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        return renderer.render().copy()

    def close(self) -> None:
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers = {}
