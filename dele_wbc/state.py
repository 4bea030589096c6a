"""The measured robot state that the controller plans from."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RobotState:
    """Measured state of the controlled joints and grippers.

    Attributes:
        q: (n,) controlled joint positions, ordered like ``RobotModel.joint_names``
            (chassis x, y, yaw; torso 1-4; head 1-2; left arm 1-7; right arm 1-7).
        qd: (n,) their velocities.
        gripper: (2,) finger closure of (left, right) [m], 0 = fully open.
        time: simulation or wall time of the measurement [s].
        robot: name of the robot the state was measured on (checked by the
            controller when set).
    """

    q: np.ndarray
    qd: np.ndarray
    gripper: np.ndarray
    time: float = 0.0
    robot: str | None = None


@dataclass(frozen=True)
class ScenePoses:
    """Measured world poses of the scene bodies the controller tracks (its moving obstacles).

    Attributes:
        bodies: (n,) scene body names.
        pos: (n, 3) their world positions [m].
        quat: (n, 4) their world orientations, wxyz.
        carried: the bodies a hand holds (a free object the hand touches): they move
            with the hand, so the plan leaves them out.
    """

    bodies: tuple[str, ...]
    pos: np.ndarray
    quat: np.ndarray
    carried: frozenset[str] = frozenset()
