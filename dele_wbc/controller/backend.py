"""What a controller backend provides: one QP step of the whole-body IK at a time.

The controller (``controller.py``) owns the loop over waypoints and iterations,
the stopping rule and the residuals; a backend owns a kinematic model and one
solve. Both backends order joints like ``RobotModel.joint_names``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class StepResult:
    """Outcome of one QP solve.

    Attributes:
        joint_limited: a joint position limit or the per-step velocity bound was active.
        collision_limited: a collision-avoidance constraint was active.
        infeasible: the QP had no solution; the configuration was left unchanged.
    """

    joint_limited: bool
    collision_limited: bool
    infeasible: bool


class Backend(Protocol):
    """One whole-body IK model and solver (mink on the MJCF, placo on the URDF)."""

    name: str

    def reset(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Set the configuration to ``q`` (controlled joints), the start of a plan; ``qd``,
        the robot's velocity there, sets the collision rows' braking margins
        (``collision.CollisionPairs.brake``) where the backend's rows are this project's."""

    @property
    def q(self) -> np.ndarray:
        """Current configuration (controlled joints), a copy."""

    def ee_poses(self) -> np.ndarray:
        """(2, 4, 4) world poses of the left and right tool frames at the current q."""

    def pose_errors(self, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-arm position [m] and rotation [rad] errors to ``targets`` (2, 4, 4) at the current q."""

    def set_head_target(self, angles: np.ndarray) -> None:
        """Posture target (2,) of the head joints, used by the gaze."""

    def set_scene(self, scene) -> None:
        """Move the obstacles fixed to scene bodies where ``scene`` (``ScenePoses``, or None:
        out of reach) measured them."""

    def step(self, targets: np.ndarray, dt: float) -> StepResult:
        """Solve one QP towards ``targets`` (2, 4, 4) and integrate the result over ``dt``."""


def pose_errors(current: np.ndarray, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-arm position error [m] and rotation error [rad] between (2, 4, 4) poses."""
    dp = np.linalg.norm(current[:, :3, 3] - targets[:, :3, 3], axis=1)
    R = np.einsum("aji,ajk->aik", current[:, :3, :3], targets[:, :3, :3])
    cos = (np.trace(R, axis1=1, axis2=2) - 1.0) / 2.0
    return dp, np.arccos(np.clip(cos, -1.0, 1.0))
