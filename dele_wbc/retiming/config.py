"""``RetimingConfig``: the settings of :func:`~dele_wbc.retiming.retime`, validated on construction.

A bad field raises ``ConfigError`` naming ``RetimingConfig.field = value`` and its
range (:mod:`dele_wbc._fields`).
"""

from __future__ import annotations

from dataclasses import dataclass

from .._fields import Integer, Real, check_fields, checked

__all__ = ["RetimingConfig"]

FRACTION = Real(0.0, 1.0, open_low=True)
RATE = Real(0.0, open_low=True, unit="Hz")


@dataclass(frozen=True)
class RetimingConfig:
    """Settings of :func:`retime`.

    Attributes:
        gridpoints_per_step: TOPP-RA grid intervals per action step, aligned with
            the waypoints (steps next to a stop get 4; 125 points for H = 60 at 2).
            TOPP-RA's runtime is about linear in it, and a finer grid leaves less
            acceleration overshoot between grid points for the dense check to
            correct; ``benchmarks/bench_retiming.py --grid 1 2 3`` measures both.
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

    gridpoints_per_step: int = checked(Integer(1), 2)
    velocity_scale: float = checked(FRACTION, 1.0)
    acceleration_scale: float = checked(FRACTION, 1.0)
    grid_margin: float = checked(Real(0.0, 0.5, open_high=True), 0.02)
    dedup_tolerance: float = checked(Real(0.0, 1.0, open_high=True), 1e-6)
    dwell_min_steps: int = checked(Integer(1), 6)
    check_rate: float = checked(RATE, 500.0)
    overshoot_tolerance: float = checked(Real(0.0, 0.5, open_high=True), 0.01)
    servo_rate: float = checked(RATE, 500.0)

    def __post_init__(self) -> None:
        check_fields(self)
