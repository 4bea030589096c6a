"""``ChunkAnchor``: what the robot measured at chunk start, fixed for the whole chunk.

The EE poses ``T_ee`` (left, right) and the chassis pose ``T_b``, world frame.
A chunk's targets are computed from them (see ``targets``), so base motion
during the chunk does not move the targets.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._read import _readonly
from ._rigid import _read_poses
from .layout import ARMS


@dataclass(frozen=True, eq=False)
class ChunkAnchor:
    """What the robot measured at chunk start; fixed for the whole chunk.

    Attributes:
        ee_poses: (2, 4, 4) world poses of the left and right EE frames.
        base_pose: (4, 4) world pose of the chassis (base) frame.

    Poses are 4x4 homogeneous matrices, float64, world frame. They must be
    finite and rigid (``|R^T R - I| <= 1e-6``, ``det R > 0``, last row
    ``[0 0 0 1]``); otherwise ``ActionError``.
    """

    ee_poses: np.ndarray
    base_pose: np.ndarray

    def __post_init__(self) -> None:
        ee = _read_poses(
            self.ee_poses,
            "ChunkAnchor.ee_poses",
            (2, 4, 4),
            [f"[{i}] ({a} arm)" for i, a in enumerate(ARMS)],
        )
        base = _read_poses(self.base_pose, "ChunkAnchor.base_pose", (4, 4), [""])
        object.__setattr__(self, "ee_poses", _readonly(ee))
        object.__setattr__(self, "base_pose", _readonly(base))
