"""The controller's output: joint waypoints for one action chunk.

A ``Plan`` is what ``WholeBodyController.plan`` returns and what ``retime``
consumes. Waypoint 0 is the configuration at chunk start; waypoint k (k >= 1)
is the QP's solution for action step k - 1. Gripper bit k applies from
waypoint k + 1 on (it is commanded when the trajectory reaches that waypoint).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Plan:
    """Joint waypoints plus per-waypoint diagnostics for a chunk of H steps.

    Attributes:
        joint_names: the controlled joints, in the order of ``q``'s columns.
        q: (H + 1, n) joint waypoints; row 0 is the chunk-start configuration.
        gripper: (H, 2) gripper bits (left, right), 1 = close, 0 = open.
        position_error: (H, 2) remaining EE position error per arm [m].
        rotation_error: (H, 2) remaining EE rotation error per arm [rad].
        reached: (H,) both arms within the controller's tolerance.
        joint_limited: (H,) a joint position or velocity limit was active.
        collision_limited: (H,) a collision-avoidance constraint was active.
        infeasible: (H,) the QP had no solution; the waypoint holds the last
            feasible configuration.
    """

    joint_names: tuple[str, ...]
    q: np.ndarray
    gripper: np.ndarray
    position_error: np.ndarray
    rotation_error: np.ndarray
    reached: np.ndarray
    joint_limited: np.ndarray
    collision_limited: np.ndarray
    infeasible: np.ndarray

    @property
    def horizon(self) -> int:
        """Number of action steps H (waypoints minus one)."""
        return self.q.shape[0] - 1

    @property
    def all_reached(self) -> bool:
        return bool(np.all(self.reached))

    def summary(self) -> str:
        """One line a person can read: worst residuals and flag counts."""
        return (
            f"H={self.horizon} max_pos_err={1e3 * float(np.max(self.position_error, initial=0)):.2f}mm "
            f"max_rot_err={np.degrees(float(np.max(self.rotation_error, initial=0))):.2f}deg "
            f"unreached={int(np.sum(~self.reached))} joint_limited={int(np.sum(self.joint_limited))} "
            f"collision_limited={int(np.sum(self.collision_limited))} "
            f"infeasible={int(np.sum(self.infeasible))}"
        )
