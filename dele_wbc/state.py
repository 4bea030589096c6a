"""The measured robot state that the controller plans from."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ControllerError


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

    def __post_init__(self) -> None:
        bodies = tuple(self.bodies)
        if not all(isinstance(b, str) and b for b in bodies):
            raise ControllerError(f"ScenePoses.bodies must be body names, got {self.bodies!r}")
        for field, width in (("pos", 3), ("quat", 4)):
            value = np.asarray(getattr(self, field), dtype=float)
            if value.shape != (len(bodies), width) or not np.all(np.isfinite(value)):
                raise ControllerError(
                    f"ScenePoses.{field} must be {len(bodies)} x {width} finite numbers, got shape {value.shape}"
                )
            object.__setattr__(self, field, value)
        object.__setattr__(self, "bodies", bodies)
        object.__setattr__(self, "carried", frozenset(self.carried))
