"""Parameters of the add-ice task, each with a documented range.

Every physical and visual parameter a seed randomises is a field of
:class:`IceConfig`, declared with :func:`~dele_wbc.tasks.params.param`
(default, range, unit); :meth:`IceConfig.sample` draws each uniformly in its
range from ``numpy.random.default_rng(seed)``, every field in declaration order
even when overridden.

World layout (fixed; see :mod:`.scene`): the robot starts near the origin
facing +x; a counter runs across in front of it, its front edge at x =
``counter_x``; the ice bin stands on it in the middle (``bin_y``), its lid
hinged along its back top edge and lifted at a bar near its front edge; the
scoop lies on the counter right of the bin (y < 0), its bowl away from the
robot and its handle towards the right hand; the cup stands on the counter left
of the bin, in front of the left hand.

The cube count is fixed (:data:`~.scene.CUBE_COUNT`): it sets the model's
size, and it was chosen for the simulation's speed (``docs/tasks.md``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..params import ParamRange, check_fields, param, ranges_of, sample_config

__all__ = ["RANGES", "IceConfig", "ParamRange"]


@dataclass(frozen=True)
class IceConfig:
    """One add-ice scene: counter, bin and lid, ice, scoop, cup, robot start and rendering.

    Attributes:
        counter_height: the counter's top above the floor [m] (kitchen counters: 0.85-0.90 m).
        counter_x: x of the counter's front edge [m].
        bin_setback: the bin's front face behind the counter's front edge [m].
        bin_y: y of the bin's middle [m].
        lid_mass: the lid's mass [kg] (a plastic ice-chest lid with its bar: 0.3-0.5 kg).
        lid_damping: viscous damping of the lid's hinge [N m s/rad]: a soft-close
            hinge, so a lid let go below vertical falls shut in about a second.
        lid_frictionloss: dry friction of the lid's hinge [N m]: a friction stay,
            so a lid let go above 45-76 degrees (where its weight's moment falls
            below the friction) stays there, and one let go below falls shut.
        cube_size: the ice cubes' edge [m] (20-30 mm; one size per scene).
        cube_friction: sliding friction of ice on the scoop, cup, bin and counter
            [-] (wet ice on steel or plastic: 0.05-0.15).
        scoop_setback: the scoop's bowl centre behind the counter's front edge [m].
        scoop_y: y of the scoop's bowl centre [m].
        scoop_yaw: the scoop's yaw about +z [rad]; 0 = its handle along -x, towards the robot.
        cup_setback: the cup's centre behind the counter's front edge [m].
        cup_y: y of the cup's centre [m].
        cup_mass: the empty cup's mass [kg] (a plastic tumbler: 0.08-0.15 kg).
        robot_start_x, robot_start_y: offset of the robot's start [m].
        robot_start_yaw: yaw of the robot's start [rad].
        light_intensity: diffuse intensity of the room light [-].
        bin_rgb, cup_rgb, counter_rgb: colours, RGB in [0, 1].
    """

    counter_height: float = param(0.86, 0.84, 0.90, "m")
    counter_x: float = param(0.52, 0.50, 0.54, "m")
    bin_setback: float = param(0.10, 0.09, 0.12, "m")
    bin_y: float = param(0.0, -0.03, 0.03, "m")
    lid_mass: float = param(0.4, 0.3, 0.5, "kg")
    lid_damping: float = param(0.3, 0.2, 0.4, "N m s/rad")
    lid_frictionloss: float = param(0.2, 0.15, 0.25, "N m")
    cube_size: float = param(0.025, 0.022, 0.028, "m")
    cube_friction: float = param(0.1, 0.05, 0.15, "-")
    scoop_setback: float = param(0.18, 0.16, 0.20, "m")
    scoop_y: float = param(-0.30, -0.32, -0.28, "m")
    scoop_yaw: float = param(0.0, -math.radians(10.0), math.radians(10.0), "rad")
    cup_setback: float = param(0.12, 0.10, 0.14, "m")
    cup_y: float = param(0.30, 0.28, 0.32, "m")
    cup_mass: float = param(0.1, 0.08, 0.15, "kg")
    robot_start_x: float = param(0.0, -0.03, 0.03, "m")
    robot_start_y: float = param(0.0, -0.03, 0.03, "m")
    robot_start_yaw: float = param(0.0, -math.radians(3.0), math.radians(3.0), "rad")
    light_intensity: float = param(0.8, 0.5, 1.0, "-")
    bin_rgb: tuple[float, float, float] = param((0.85, 0.88, 0.92), (0.75, 0.78, 0.82), (0.95, 0.97, 1.0), "RGB")
    cup_rgb: tuple[float, float, float] = param((0.20, 0.45, 0.80), (0.10, 0.30, 0.60), (0.35, 0.60, 0.95), "RGB")
    counter_rgb: tuple[float, float, float] = param((0.45, 0.35, 0.25), (0.35, 0.25, 0.15), (0.60, 0.50, 0.40), "RGB")

    def __post_init__(self) -> None:
        check_fields(self)

    @classmethod
    def sample(cls, seed: int | None, **overrides: Any) -> IceConfig:
        """Draw every field uniformly in its range; ``overrides`` replace draws.

        Raises:
            ConfigError: an override names an unknown field or lies outside its range.
        """
        return sample_config(cls, seed, **overrides)


RANGES: Mapping[str, ParamRange] = ranges_of(IceConfig)
"""Range and unit of every :class:`IceConfig` field, in declaration order."""
