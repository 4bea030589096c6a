"""Offscreen rendering of a task scene's cameras: one renderer per image size, shadows off.

With EGL on the CPU (Mesa llvmpipe) shadows cost about 10x a frame, so the views
are rendered without shadows and reflections. Renderers hold a GL context: make one
:class:`SceneRenderer` per compiled model and ``close`` it before the model goes.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..errors import DeleWbcError

__all__ = ["SceneRenderer"]


class SceneRenderer:
    """Renders ``model``'s cameras from a ``data``; the renderers are made on first use per size."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}

    def _renderer(self, size: tuple[int, int]) -> mujoco.Renderer:
        if size not in self._renderers:
            try:
                renderer = mujoco.Renderer(self.model, height=size[0], width=size[1])
            except mujoco.FatalError as exc:
                raise DeleWbcError(
                    f"cannot render ({exc}); without a display set MUJOCO_GL=egl before mujoco is "
                    "imported (importing dele_wbc first does it)"
                ) from exc
            self._renderers[size] = renderer
        return self._renderers[size]

    def render(self, data: mujoco.MjData, camera: str, size: tuple[int, int]) -> np.ndarray:
        """The view of ``camera`` (uint8 H x W x 3)."""
        renderer = self._renderer(size)
        renderer.update_scene(data, camera=camera)
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0  # 10x faster on llvmpipe
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        return renderer.render().copy()

    def close(self) -> None:
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers = {}
