"""Whether a parallel gripper holds a part between its two pads.

A stable grasp is the part squeezed between both pads, not touched, pinched at
the fingertips or rested on. From the contacts of each pad with the part, with
normals ``n_i`` (unit, from the pad into the part) and normal forces ``f_i``:

    F_p = sum_i f_i                         (pad p's total normal force)
    n_p = sum_i f_i n_i / |sum_i f_i n_i|   (its force-weighted mean normal)

the part is held when both pads push, ``F_L >= min_force`` and ``F_R >= min_force``,
from opposite sides,

    n_L . n_R <= -cos(max_angle).

Why this separates the cases the gripper's close bit and a touch test cannot:
pads closed on a round grip between their faces push along the faces' normals,
exactly opposed; fingertips resting on top of the grip push down on it from
both sides (normals within 60 degrees of each other, ``n_L . n_R > 0``);
fingertips pinching the grip at their edges push through the grip's axis from
points that are not across it, so the normals meet at an angle (``2 atan(2
delta / d)`` for a grip of diameter ``d`` whose axis lies ``delta`` beyond the
fingertips: over 20 degrees from ``delta`` = 2 mm on a 21 mm grip); one pad
alone, or an open gripper around the grip, leaves a pad without force.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

__all__ = ["PadLoad", "held_between_pads"]


@dataclass
class PadLoad:
    """One pad's contacts with one part, accumulated: total force and force-weighted normal.

    Attributes:
        force: total normal force [N].
        weighted_normal: ``sum_i f_i n_i`` [N], normals from the pad into the part.
    """

    force: float = 0.0
    weighted_normal: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def add(self, normal: np.ndarray, force: float) -> None:
        """Add one contact: unit ``normal`` from the pad into the part, normal ``force`` [N]."""
        self.force += float(force)
        self.weighted_normal = self.weighted_normal + float(force) * np.asarray(normal, float)

    @classmethod
    def of(cls, contacts: Iterable[tuple[np.ndarray, float]]) -> PadLoad:
        """The load of ``(normal, force)`` pairs."""
        load = cls()
        for normal, force in contacts:
            load.add(normal, force)
        return load

    @property
    def normal(self) -> np.ndarray | None:
        """The force-weighted mean unit normal, None without force."""
        norm = float(np.linalg.norm(self.weighted_normal))
        return self.weighted_normal / norm if norm > 0.0 else None


def held_between_pads(left: PadLoad, right: PadLoad, min_force: float, max_angle: float) -> bool:
    """Whether the part is squeezed between the pads; see the module docstring.

    Args:
        left, right: the two pads' loads on the part.
        min_force: the least total normal force of each pad [N].
        max_angle: the largest angle [rad] between ``n_L`` and ``-n_R``.
    """
    if left.force < min_force or right.force < min_force:
        return False
    n_l, n_r = left.normal, right.normal
    if n_l is None or n_r is None:
        return False
    return float(n_l @ n_r) <= -math.cos(max_angle)
