"""Parameters of the microwave popcorn task, each with a documented range.

Every physical and visual parameter a seed randomises is a field of
:class:`MicrowaveConfig`, declared with :func:`~dele_wbc.tasks.params.param`
(default, range, unit); :meth:`MicrowaveConfig.sample` draws each uniformly in
its range from ``numpy.random.default_rng(seed)``, every field in declaration
order even when overridden.

World layout (fixed; see :mod:`.scene`): the robot starts near the origin
facing +x; a counter runs across in front of it; the microwave stands on it,
its front face (the closed door's back plane) at x = ``microwave_x``, its
middle at y = ``microwave_y``, the door hinged on its left (+y) and pulled open
towards the robot by a recessed grip at its right edge; the control panel with
the start button is right of the door; the popcorn package stands on its
150 x 30 mm edge on the counter to the right of the microwave.

Figures for the ranges (``tests/test_articulated_catch.py``, docs/decisions.md):
the catch lets the door go under a pull at the grip of about ``catch_spring /
70`` N (11-20 N over the range; measured with a 10 N/s ramp in this scene:
12.2, 16.3 and 20.5 N at 800, 1100 and 1400 N/m) and engages from a push of a
few newtons; the button closes its switch under ``button_spring * (preload +
threshold)`` = 2.4-4 N.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..params import ParamRange, check_fields, param, ranges_of, sample_config

__all__ = ["RANGES", "MicrowaveConfig", "ParamRange"]


@dataclass(frozen=True)
class MicrowaveConfig:
    """One microwave scene: counter, appliance, package, robot start and rendering.

    Attributes:
        counter_height: the counter's top above the floor [m] (kitchen counters:
            0.85-0.90 m; the microwave's door grip then sits 0.96-1.04 m high).
        microwave_x: x of the cabinet's front face [m] (the counter's front edge
            is ``COUNTER_SETBACK`` in front of it).
        microwave_y: y of the cabinet's middle [m].
        door_mass: the door leaf's mass [kg] (a microwave door with its glass: 1-1.5 kg).
        hinge_damping: viscous damping of the door hinge [N m s/rad].
        hinge_frictionloss: dry friction of the door hinge [N m]: the door stays
            where it is let go (there is no gravity moment about a vertical hinge).
        catch_spring: the catch plunger's spring [N/m]; with its 3 mm preload and
            4 mm engagement it sets the pull that opens the door.
        button_spring: the start button's return spring [N/m].
        package_setback: the package centre's distance behind the counter's front edge [m].
        package_y: y of the package centre [m].
        package_yaw: the package's yaw about +z [rad]; 0 = its 150 mm side along +x.
        package_mass: [kg] (a box of popcorn bags: about 0.1 kg).
        robot_start_x, robot_start_y: offset of the robot's start [m].
        robot_start_yaw: yaw of the robot's start [rad].
        light_intensity: diffuse intensity of the room light [-].
        cabinet_rgb, package_rgb, counter_rgb: colours, RGB in [0, 1].
    """

    counter_height: float = param(0.86, 0.84, 0.90, "m")
    microwave_x: float = param(0.70, 0.68, 0.72, "m")
    microwave_y: float = param(0.0, -0.03, 0.03, "m")
    door_mass: float = param(1.2, 0.9, 1.5, "kg")
    hinge_damping: float = param(0.1, 0.05, 0.3, "N m s/rad")
    hinge_frictionloss: float = param(0.1, 0.05, 0.2, "N m")
    catch_spring: float = param(1100.0, 800.0, 1400.0, "N/m")
    button_spring: float = param(400.0, 300.0, 500.0, "N/m")
    package_setback: float = param(0.12, 0.11, 0.14, "m")
    package_y: float = param(-0.41, -0.44, -0.38, "m")
    package_yaw: float = param(0.0, -math.radians(15.0), math.radians(15.0), "rad")
    package_mass: float = param(0.1, 0.08, 0.12, "kg")
    robot_start_x: float = param(0.0, -0.03, 0.03, "m")
    robot_start_y: float = param(0.0, -0.03, 0.03, "m")
    robot_start_yaw: float = param(0.0, -math.radians(3.0), math.radians(3.0), "rad")
    light_intensity: float = param(0.8, 0.5, 1.0, "-")
    cabinet_rgb: tuple[float, float, float] = param((0.85, 0.85, 0.83), (0.70, 0.70, 0.70), (0.95, 0.95, 0.95), "RGB")
    package_rgb: tuple[float, float, float] = param((0.85, 0.15, 0.12), (0.70, 0.05, 0.05), (0.95, 0.30, 0.20), "RGB")
    counter_rgb: tuple[float, float, float] = param((0.45, 0.35, 0.25), (0.35, 0.25, 0.15), (0.60, 0.50, 0.40), "RGB")

    def __post_init__(self) -> None:
        check_fields(self)

    @classmethod
    def sample(cls, seed: int | None, **overrides: Any) -> MicrowaveConfig:
        """Draw every field uniformly in its range; ``overrides`` replace draws.

        Raises:
            ConfigError: an override names an unknown field or lies outside its range.
        """
        return sample_config(cls, seed, **overrides)


RANGES: Mapping[str, ParamRange] = ranges_of(MicrowaveConfig)
"""Range and unit of every :class:`MicrowaveConfig` field, in declaration order."""
