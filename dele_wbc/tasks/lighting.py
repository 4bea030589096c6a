"""The room light every task scene has: a spot behind and above the robot, aimed at the task.

Shadows stay on in the model (videos); the policy cameras' renderer turns them off
for speed (``TaskEnv``), so the light costs the 96 px views nothing.
"""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = ["add_room_light"]


def add_room_light(spec: mujoco.MjSpec, name: str, source, target, intensity: float, ambient: float = 0.15) -> None:
    """A 60-degree spot light at ``source`` aimed at ``target`` (world [m]), diffuse ``intensity``."""
    source = np.asarray(source, dtype=float)
    aim = np.asarray(target, dtype=float) - source
    spec.worldbody.add_light(
        name=name,
        pos=source,
        dir=aim / np.linalg.norm(aim),
        diffuse=[intensity] * 3,
        specular=[0.2, 0.2, 0.2],
        ambient=[ambient] * 3,
        cutoff=60.0,
        castshadow=True,
    )
