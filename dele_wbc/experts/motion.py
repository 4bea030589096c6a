"""Motion primitives the scripted experts share: rotations about z, and a bounded-speed path.

:func:`path_towards` turns a goal pose into the next chunk's poses: the position moves
along the straight line and the orientation along the slerp, both on one cubic ease
``s(t) = 3 u^2 - 2 u^3`` with ``u = t / T`` and
``T = max(|dp| / speed, angle / angular_speed)``, so neither the hand's speed nor its
rotation rate exceeds its bound, and the path starts and stops smoothly for the retimer.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from ..actions import ActionChunk, chunk_from_poses

__all__ = ["chunk_towards", "path_towards", "rot_z"]


def rot_z(angle: float) -> np.ndarray:
    """The 3x3 rotation by ``angle`` [rad] about +z."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def path_towards(
    start: np.ndarray, goal: np.ndarray, steps: int, rate: float, speed: float, angular_speed: float
) -> np.ndarray:
    """(steps, 4, 4) poses from ``start`` towards ``goal``, at most ``speed`` [m/s] and
    ``angular_speed`` [rad/s] at ``rate`` steps per second, then resting on ``goal``."""
    dp = goal[:3, 3] - start[:3, 3]
    rots = Rotation.from_matrix(np.stack([start[:3, :3], goal[:3, :3]]))
    angle = (rots[1] * rots[0].inv()).magnitude()
    duration = max(np.linalg.norm(dp) / speed, angle / angular_speed, 1e-9)
    s = np.clip(np.arange(1, steps + 1) / rate / duration, 0.0, 1.0)
    s = s * s * (3.0 - 2.0 * s)
    out = np.tile(np.eye(4), (steps, 1, 1))
    out[:, :3, 3] = start[:3, 3] + s[:, None] * dp
    out[:, :3, :3] = Slerp([0.0, 1.0], rots)(s).as_matrix()
    return out


def chunk_towards(ee: np.ndarray, goals, bits, base: np.ndarray, config) -> ActionChunk:
    """The next chunk of an expert: both hands from ``ee`` (2, 4, 4) towards ``goals``
    (left, right) on :func:`path_towards`, the gripper ``bits`` (left, right) held, in the
    chassis frame ``base``; ``config`` gives the ``horizon``, ``action_rate``, ``speed``
    and ``angular_speed``."""
    H = config.horizon
    poses = np.empty((H + 1, 2, 4, 4))
    poses[0] = ee
    for arm, goal in enumerate(goals):
        poses[1:, arm] = path_towards(ee[arm], goal, H, config.action_rate, config.speed, config.angular_speed)
    gripper = np.tile(np.asarray(bits, dtype=np.int8), (H, 1))
    return chunk_from_poses(poses, base, gripper)
