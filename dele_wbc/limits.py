"""Joint limits of a set of joints, as the controller and the retimer use them.

All arrays are indexed like ``names``. Units: rad or m (position), rad/s or
m/s (velocity), rad/s^2 or m/s^2 (acceleration).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import RobotDescriptionError


@dataclass(frozen=True)
class JointLimits:
    """Position, velocity and acceleration limits of an ordered set of joints.

    Attributes:
        names: joint names, in the order of every array below.
        lower, upper: position limits; ``-inf``/``inf`` where a joint is unlimited
            (the planar chassis joints).
        velocity: symmetric velocity limit, ``|qd_i| <= velocity_i``.
        acceleration: symmetric acceleration limit, ``|qdd_i| <= acceleration_i``.
    """

    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.names)
        for field in ("lower", "upper", "velocity", "acceleration"):
            value = np.asarray(getattr(self, field), dtype=float)
            if value.shape != (n,):
                raise RobotDescriptionError(f"JointLimits.{field} has shape {value.shape}, expected ({n},)")
            object.__setattr__(self, field, value)
        if np.any(self.lower > self.upper):
            bad = [self.names[i] for i in np.flatnonzero(self.lower > self.upper)]
            raise RobotDescriptionError(f"lower > upper for joints {bad}")
        if np.any(self.velocity <= 0) or np.any(self.acceleration <= 0):
            raise RobotDescriptionError("velocity and acceleration limits must be positive")

    def __len__(self) -> int:
        return len(self.names)

    def subset(self, names: tuple[str, ...] | list[str]) -> JointLimits:
        """The limits of ``names``, in that order."""
        index = {name: i for i, name in enumerate(self.names)}
        missing = [name for name in names if name not in index]
        if missing:
            raise RobotDescriptionError(f"unknown joints {missing}")
        idx = [index[name] for name in names]
        return JointLimits(
            names=tuple(names),
            lower=self.lower[idx],
            upper=self.upper[idx],
            velocity=self.velocity[idx],
            acceleration=self.acceleration[idx],
        )
