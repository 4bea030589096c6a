"""Parameters of the door task, each with a documented range.

Every physical and visual parameter that a seed randomises is a field of
:class:`DoorConfig`. A field's range and unit live in its metadata and are
collected in :data:`RANGES`; :meth:`DoorConfig.sample` draws each field
uniformly in its range,

    x_i ~ U[low_i, high_i]   (componentwise for the RGB colours),

from ``numpy.random.default_rng(seed)``. Every field is drawn, in declaration
order, even when it is overridden, so overriding one field never changes the
draws of the others.

World layout (fixed): the robot starts near the world origin facing +x; the
floor is z = 0; the closed leaf's robot-side face and the wall's robot-side
face lie in the plane x = ``wall_x``; the door opens by pushing (towards +x)
about a vertical hinge on the robot's left (y > 0); the lever is on the right
of the leaf, on the robot's side. See :mod:`dele_wbc.tasks.door.scene`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ...errors import ConfigError
from ..params import ParamRange, check_fields, param, ranges_of, sample_config

__all__ = ["BOLT_PROTRUSION", "LATCH_ENGAGEMENT", "LATCH_GAP", "LEVER_RANGE", "RANGES", "DoorConfig"]

# Bolt retraction [m] at which the bolt tip clears the keeper: the bolt sticks
# out 14 mm past the leaf edge and the latch-side gap to the jamb is 4 mm, so
# 10 mm of the bolt sit behind the keeper when the door is closed. The scene
# builds its geometry from these numbers.
BOLT_PROTRUSION = 0.014
LATCH_GAP = 0.004
LATCH_ENGAGEMENT = BOLT_PROTRUSION - LATCH_GAP

# Mechanical range of the lever [rad]: 0 at rest (horizontal), positive turned down.
LEVER_RANGE = (0.0, 0.8)


@dataclass(frozen=True)
class DoorConfig:
    """One door: geometry, joint dynamics, latch, robot start offset and rendering.

    ``DoorConfig()`` is the nominal door. Ranges are in :data:`RANGES`.

    Attributes:
        door_width: leaf width, hinge edge to latch edge [m]. The latch edge stays
            put (the handle stays in front of the right arm); the hinge moves.
        leaf_mass: leaf mass [kg]; its inertia is that of a uniform 2.0 x 0.04 m box.
        handle_height: height of the lever's pivot axis above the floor [m]; at
            rest the grip is horizontal, so this is also the grip's height.
        hinge_damping: viscous damping of the door hinge [N m s/rad]: the
            closer's hydraulic check as much as the hinge's own. With the
            closer's range it closes every door of the ranges from 90 degrees
            and re-latches it in 1.0-3.8 s, at most 2 rad/s at the stop.
        hinge_frictionloss: dry friction of the door hinge [N m].
        closer_torque: the closer's closing moment at the closed position,
            ``tau_c(0)`` [N m]. With ``closer_rate`` it gives the closing moment
            ``tau_c(theta) = closer_torque + closer_rate * theta``, which
            falls with the opening angle as a rack-and-pinion closer's does
            (its arm loses leverage faster than its spring gains force). The
            ranges keep ``tau_c`` between 3.9 N m (90 degrees, weakest) and
            10 N m (closed, strongest): more than twice the largest hinge
            friction up to 90 degrees, so every door closes and re-latches, and
            below what accessibility rules allow at the handle (BS 8300 /
            Approved Document M: under 30 N between 0 and 30 degrees, under
            22.5 N between 30 and 60). Opening the door takes
            ``(tau_c(theta) + frictionloss) / r`` at a point ``r`` from the
            hinge: 9.5-17 N at the handle (``r`` 0.67-0.77 m) when closed,
            7-16 N at 55 degrees; holding it open at 55 degrees takes 4.6-14 N
            at the handle, 16-34 N at the expert's push point (0.32 m).
            ``closer_torque = closer_rate = 0`` is the door without a closer:
            accepted, never drawn.
        closer_rate: change of the closing moment per radian of opening
            [N m/rad], negative: the moment falls as the door opens.
        lever_spring: return spring of the lever [N m/rad]; preloaded (spring
            reference -0.4 rad) so the lever rests firmly on its stop.
        latch_spring: spring pushing the bolt out [N/m] (preloaded by 5 mm).
        latch_travel: bolt retraction per radian of lever rotation [m/rad], the
            linear coefficient of the lever-bolt joint equality.
        robot_start_x, robot_start_y: offset of the robot's start [m], applied
            to the robot by the environment, not to the door.
        robot_start_yaw: yaw of the robot's start about +z [rad], applied by the
            environment.
        wall_x: x of the wall's (and closed leaf's) robot-side face [m].
        light_intensity: diffuse intensity of the door light [-].
        leaf_rgb, wall_rgb: colours of the leaf and of the wall and frame, RGB in [0, 1].
    """

    door_width: float = param(0.85, 0.80, 0.90, "m")
    leaf_mass: float = param(15.0, 10.0, 20.0, "kg")
    handle_height: float = param(1.00, 0.85, 1.10, "m")
    hinge_damping: float = param(4.5, 4.0, 5.5, "N m s/rad")
    hinge_frictionloss: float = param(0.8, 0.3, 1.5, "N m")
    closer_torque: float = param(8.5, 7.0, 10.0, "N m", also=(0.0,))
    closer_rate: float = param(-1.25, -2.0, -0.5, "N m/rad", also=(0.0,))
    lever_spring: float = param(1.0, 0.5, 1.5, "N m/rad")
    latch_spring: float = param(200.0, 100.0, 400.0, "N/m")
    latch_travel: float = param(0.028, 0.020, 0.035, "m/rad")
    robot_start_x: float = param(0.0, -0.05, 0.05, "m")
    robot_start_y: float = param(0.0, -0.05, 0.05, "m")
    robot_start_yaw: float = param(0.0, -math.radians(5.0), math.radians(5.0), "rad")
    wall_x: float = param(0.85, 0.80, 0.90, "m")
    light_intensity: float = param(0.8, 0.5, 1.0, "-")
    leaf_rgb: tuple[float, float, float] = param((0.62, 0.45, 0.28), (0.45, 0.30, 0.15), (0.80, 0.60, 0.40), "RGB")
    wall_rgb: tuple[float, float, float] = param((0.88, 0.86, 0.82), (0.75, 0.75, 0.70), (0.95, 0.95, 0.95), "RGB")

    def __post_init__(self) -> None:
        check_fields(self)
        if (self.closer_torque == 0.0) != (self.closer_rate == 0.0):
            raise ConfigError(
                f"DoorConfig.closer_torque = {self.closer_torque} and closer_rate = "
                f"{self.closer_rate}: both are 0 (no closer) or both in their ranges"
            )

    @property
    def has_closer(self) -> bool:
        """Whether the door has a closer (``closer_torque > 0``)."""
        return self.closer_torque > 0.0

    def closer_moment(self, door_angle: float) -> float:
        """The closer's closing moment [N m] at ``door_angle`` [rad]:
        ``closer_torque + closer_rate * door_angle``."""
        return self.closer_torque + self.closer_rate * door_angle

    @property
    def lever_release_angle(self) -> float:
        """Lever angle [rad] beyond which the bolt clears the keeper.

        ``theta_release = LATCH_ENGAGEMENT / latch_travel`` (0.36 rad, 20 degrees,
        for the nominal door; 0.29-0.50 rad over the range of ``latch_travel``).
        """
        return LATCH_ENGAGEMENT / self.latch_travel

    @classmethod
    def sample(cls, seed: int | None, **overrides: Any) -> DoorConfig:
        """Draw every field uniformly in its range; ``overrides`` replace draws.

        The draws come from ``numpy.random.default_rng(seed)``, so a seed gives
        the same door on every machine; ``seed=None`` draws fresh entropy.

        Raises:
            ConfigError: an override names an unknown field or lies outside its range.
        """
        return sample_config(cls, seed, **overrides)


RANGES: Mapping[str, ParamRange] = ranges_of(DoorConfig)
"""Range and unit of every :class:`DoorConfig` field, in declaration order."""
