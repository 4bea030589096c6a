"""Parameters of the Pepsi retrieval task, each with a documented range.

Every physical and visual parameter that a seed randomises is a field of
:class:`PepsiConfig`, declared with :func:`~dele_wbc.tasks.params.param`;
:meth:`PepsiConfig.sample` draws each field uniformly in its range,

    x_i ~ U[low_i, high_i]   (componentwise for the RGB colours),

from ``numpy.random.default_rng(seed)``, every field in declaration order even
when it is overridden, so overriding one field never changes the others.

World layout (fixed; see :mod:`.scene`): the robot starts near the world origin
facing +x; the refrigerator stands ahead of it and to its right, its front
(gasket) plane at x = ``fridge_x``, its cabinet centred on y = ``fridge_y``;
the door is hinged on the cabinet's right side (y < 0) and opens towards the
robot, swinging to the right, out of the way of both arms (its free edge passes
the chassis' front-right corner 7 cm to its right); the vertical pull bar is on
the door's left edge, in front of the right hand. The target can
stands at the front of the can shelf, on its left, among two distractors: one
in the front row to its right, one in the back row behind and to its right.

Derived figures, for the nominal fridge: the pull bar sits 0.49 m from the
hinge axis, so the seal's 9-13 N m hold (``seal_moment``) plus the hinge's
0.3-0.8 N m of dry friction take 19-29 N at the bar to break (the seal's
breakaway force; :func:`~dele_wbc.tasks.articulated.seal.breakaway_force`);
the can's centre is 0.96-1.04 m above the floor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ..params import check_fields, param, ranges_of, sample_config

__all__ = ["CAN_HALF_HEIGHT", "CAN_RADIUS", "RANGES", "PepsiConfig"]

CAN_RADIUS = 0.033
"""Radius of every can [m] (a 66 mm can)."""
CAN_HALF_HEIGHT = 0.061
"""Half height of every can [m] (a 122 mm can)."""


@dataclass(frozen=True)
class PepsiConfig:
    """One refrigerator with its cans, the robot start offset and the rendering.

    ``PepsiConfig()`` is the nominal scene; ranges are in :data:`RANGES`.

    Attributes:
        fridge_x: x of the cabinet's front (gasket) plane [m]; the closed door's
            outer face is 53 mm nearer the robot.
        fridge_y: y of the cabinet's centre [m].
        door_width: width of the door and of the cabinet [m]; the hinge is on
            the cabinet's right side (y = fridge_y - door_width / 2).
        door_mass: door mass [kg], spread as a uniform slab.
        handle_height: height of the pull bar's middle [m].
        shelf_height: height of the can shelf's top face [m]; the cans stand on it.
        hinge_damping: viscous damping of the door hinge [N m s/rad].
        hinge_frictionloss: dry friction of the door hinge [N m]. With no closer,
            it (and the damping) keep an opened door where it was left.
        seal_moment: the gasket seal's holding moment on the closed door [N m]
            (:class:`~dele_wbc.tasks.articulated.seal.SealParams` ``holding_moment``).
        target_offset_y: the target can's y relative to ``fridge_y`` [m] (left of
            centre, a finger's width clear of the cabinet's left wall).
        target_depth: the target can's centre behind the front plane [m].
        right_gap: y distance from the target to the front distractor on its
            right (-y) [m]; wide enough for an open gripper's finger between two
            cans (the open pads clear 17 mm of a can's side).
        right_depth: the front distractor's centre behind the front plane [m].
        back_gap: y distance from the target to the back-row distractor on its
            right [m].
        back_depth: the back-row distractor's centre behind the front plane [m]
            (behind the target's fingertips' reach).
        can_mass: mass of each can [kg] (a full 330 ml can).
        robot_start_x, robot_start_y: offset of the robot's start [m].
        robot_start_yaw: yaw of the robot's start about +z [rad].
        light_intensity: diffuse intensity of the scene light [-].
        cabinet_rgb: colour of the cabinet and door, RGB in [0, 1].
        target_rgb: the target (Pepsi) can's colour: blues.
        back_rgb, right_rgb: the distractors' colours: reds and greens (never blue).
    """

    fridge_x: float = param(0.80, 0.78, 0.82, "m")
    fridge_y: float = param(-0.32, -0.34, -0.30, "m")
    door_width: float = param(0.54, 0.52, 0.56, "m")
    door_mass: float = param(7.5, 6.0, 9.0, "kg")
    handle_height: float = param(1.02, 0.95, 1.10, "m")
    shelf_height: float = param(0.92, 0.90, 0.98, "m")
    hinge_damping: float = param(1.5, 1.0, 2.5, "N m s/rad")
    hinge_frictionloss: float = param(0.5, 0.3, 0.8, "N m")
    seal_moment: float = param(11.0, 9.0, 13.0, "N m")
    target_offset_y: float = param(0.14, 0.12, 0.15, "m")
    target_depth: float = param(0.14, 0.13, 0.15, "m")
    back_gap: float = param(0.08, 0.075, 0.09, "m")
    right_gap: float = param(0.135, 0.125, 0.145, "m")
    back_depth: float = param(0.28, 0.26, 0.32, "m")
    right_depth: float = param(0.17, 0.15, 0.20, "m")
    can_mass: float = param(0.35, 0.33, 0.37, "kg")
    robot_start_x: float = param(0.0, -0.05, 0.05, "m")
    robot_start_y: float = param(0.0, -0.05, 0.05, "m")
    robot_start_yaw: float = param(0.0, -math.radians(5.0), math.radians(5.0), "rad")
    light_intensity: float = param(0.8, 0.5, 1.0, "-")
    cabinet_rgb: tuple[float, float, float] = param((0.90, 0.91, 0.92), (0.80, 0.80, 0.80), (0.97, 0.97, 0.97), "RGB")
    target_rgb: tuple[float, float, float] = param((0.05, 0.20, 0.65), (0.02, 0.10, 0.50), (0.12, 0.30, 0.85), "RGB")
    back_rgb: tuple[float, float, float] = param((0.80, 0.08, 0.08), (0.65, 0.02, 0.02), (0.95, 0.20, 0.15), "RGB")
    right_rgb: tuple[float, float, float] = param((0.15, 0.65, 0.20), (0.05, 0.50, 0.10), (0.35, 0.85, 0.35), "RGB")

    def __post_init__(self) -> None:
        check_fields(self)

    @property
    def hinge_y(self) -> float:
        """y of the door's hinge axis (the cabinet's right side) [m]."""
        return self.fridge_y - self.door_width / 2

    @classmethod
    def sample(cls, seed: int | None, **overrides: Any) -> PepsiConfig:
        """Draw every field uniformly in its range; ``overrides`` replace draws.

        Raises:
            ConfigError: an override names an unknown field or lies outside its range.
        """
        return sample_config(cls, seed, **overrides)


RANGES = ranges_of(PepsiConfig)
"""Range and unit of every :class:`PepsiConfig` field, in declaration order."""
