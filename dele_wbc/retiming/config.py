"""``RetimingConfig``: the settings of :func:`~dele_wbc.retiming.retime`, validated on construction."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ConfigError

__all__ = ["RetimingConfig"]


@dataclass(frozen=True)
class RetimingConfig:
    """Settings of :func:`retime`.

    Attributes:
        gridpoints_per_step: TOPP-RA grid intervals per action step, aligned with
            the waypoints (steps next to a stop get 4; 125 points for H = 60 at 2).
            TOPP-RA's runtime is about linear in it; on a uniform grid of 23 DoF x 61
            waypoints (2 vCPU): 1 -> ~2 ms with ~5 % acceleration overshoot between
            grid points, 2 -> ~3 ms with ~1 %, 3 -> ~4.4 ms with < 1 %.
        velocity_scale: fraction of the joint velocity limits to use, in (0, 1].
        acceleration_scale: fraction of the joint acceleration limits, in (0, 1].
        grid_margin: TOPP-RA sees the acceleration limits shrunk by this fraction,
            because its constraints hold only on the grid; with it the dense check
            rarely has to scale time.
        dedup_tolerance: waypoints closer than this (max-norm, rad or m) to the last
            kept waypoint are merged into it.
        dwell_min_steps: a hold of at least this many merged steps (or any hold at
            the end) is a pause: the trajectory stops on the waypoint and waits the
            hold's nominal duration. A shorter hold (a repeated action, e.g. a 10 Hz
            policy replayed at 30 Hz) is spread: the motion to the next waypoint
            takes its time instead of stopping.
        check_rate: sample rate of the dense limit check [Hz].
        overshoot_tolerance: relative excess over a limit that the dense check
            accepts (0.01 = 1 %).
        servo_rate: default rate of :meth:`Trajectory.servo_samples` [Hz].
    """

    gridpoints_per_step: int = 2
    velocity_scale: float = 1.0
    acceleration_scale: float = 1.0
    grid_margin: float = 0.02
    dedup_tolerance: float = 1e-6
    dwell_min_steps: int = 6
    check_rate: float = 500.0
    overshoot_tolerance: float = 0.01
    servo_rate: float = 500.0

    def __post_init__(self) -> None:
        if not (isinstance(self.gridpoints_per_step, int) and self.gridpoints_per_step >= 1):
            raise ConfigError(f"gridpoints_per_step must be an int >= 1, got {self.gridpoints_per_step!r}")
        for name in ("velocity_scale", "acceleration_scale"):
            value = getattr(self, name)
            if not 0.0 < value <= 1.0:
                raise ConfigError(f"{name} must be in (0, 1], got {value!r}")
        if not 0.0 <= self.grid_margin < 0.5:
            raise ConfigError(f"grid_margin must be in [0, 0.5), got {self.grid_margin!r}")
        if not 0.0 <= self.dedup_tolerance < 1.0:
            raise ConfigError(f"dedup_tolerance must be in [0, 1), got {self.dedup_tolerance!r}")
        if not (isinstance(self.dwell_min_steps, int) and self.dwell_min_steps >= 1):
            raise ConfigError(f"dwell_min_steps must be an int >= 1, got {self.dwell_min_steps!r}")
        if not 0.0 <= self.overshoot_tolerance < 0.5:
            raise ConfigError(f"overshoot_tolerance must be in [0, 0.5), got {self.overshoot_tolerance!r}")
        for name in ("check_rate", "servo_rate"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"{name} must be positive and finite, got {value!r}")
