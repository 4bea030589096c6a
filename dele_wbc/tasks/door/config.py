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
from dataclasses import dataclass, field, fields
from types import MappingProxyType
from typing import Any

import numpy as np

from ...errors import ConfigError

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
class ParamRange:
    """The closed range ``[low, high]`` of one :class:`DoorConfig` field.

    For a colour field, ``low`` and ``high`` are RGB triples and the range holds
    componentwise.
    """

    low: float | tuple[float, ...]
    high: float | tuple[float, ...]
    unit: str

    def contains(self, value: float | tuple[float, ...]) -> bool:
        lo, hi, v = np.atleast_1d(self.low), np.atleast_1d(self.high), np.atleast_1d(value)
        if v.shape != lo.shape or not np.all(np.isfinite(v)):
            return False
        return bool(np.all((lo <= v) & (v <= hi)))

    def sample(self, rng: np.random.Generator) -> float | tuple[float, ...]:
        if isinstance(self.low, tuple):
            return tuple(float(x) for x in rng.uniform(self.low, self.high))
        return float(rng.uniform(self.low, self.high))

    def __str__(self) -> str:
        return f"[{self.low}, {self.high}] {self.unit}"


def _param(default: Any, low: Any, high: Any, unit: str) -> Any:
    return field(default=default, metadata={"range": ParamRange(low, high, unit)})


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
        hinge_damping: viscous damping of the door hinge [N m s/rad].
        hinge_frictionloss: dry friction of the door hinge [N m].
        closer_stiffness: torsional closer spring about the hinge,
            ``tau = -k * door_angle`` [N m/rad]; 0 disables the closer.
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

    door_width: float = _param(0.85, 0.80, 0.90, "m")
    leaf_mass: float = _param(15.0, 10.0, 20.0, "kg")
    handle_height: float = _param(1.00, 0.85, 1.10, "m")
    hinge_damping: float = _param(1.5, 0.5, 3.0, "N m s/rad")
    hinge_frictionloss: float = _param(0.8, 0.3, 1.5, "N m")
    closer_stiffness: float = _param(0.5, 0.0, 2.0, "N m/rad")
    lever_spring: float = _param(1.0, 0.5, 1.5, "N m/rad")
    latch_spring: float = _param(200.0, 100.0, 400.0, "N/m")
    latch_travel: float = _param(0.028, 0.020, 0.035, "m/rad")
    robot_start_x: float = _param(0.0, -0.05, 0.05, "m")
    robot_start_y: float = _param(0.0, -0.05, 0.05, "m")
    robot_start_yaw: float = _param(0.0, -math.radians(5.0), math.radians(5.0), "rad")
    wall_x: float = _param(0.85, 0.80, 0.90, "m")
    light_intensity: float = _param(0.8, 0.5, 1.0, "-")
    leaf_rgb: tuple[float, float, float] = _param(
        (0.62, 0.45, 0.28), (0.45, 0.30, 0.15), (0.80, 0.60, 0.40), "RGB"
    )
    wall_rgb: tuple[float, float, float] = _param(
        (0.88, 0.86, 0.82), (0.75, 0.75, 0.70), (0.95, 0.95, 0.95), "RGB"
    )

    def __post_init__(self) -> None:
        for f in fields(self):
            value = _coerce(f.name, getattr(self, f.name))
            _check(f.name, value)
            object.__setattr__(self, f.name, value)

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
        for name, value in overrides.items():
            if name not in RANGES:
                raise ConfigError(
                    f"unknown DoorConfig field {name!r}; known fields: {sorted(RANGES)}"
                )
            _check(name, _coerce(name, value))
        rng = np.random.default_rng(seed)
        drawn = {name: r.sample(rng) for name, r in RANGES.items()}
        drawn.update(overrides)
        return cls(**drawn)


def _coerce(name: str, value: Any) -> float | tuple[float, ...]:
    expected = RANGES[name].low
    try:
        if isinstance(expected, tuple):
            return tuple(float(x) for x in value)
        if isinstance(value, (bool, np.bool_)):
            raise TypeError("bool is not a number")
        return float(value)
    except (TypeError, ValueError) as exc:
        kind = f"{len(expected)} numbers" if isinstance(expected, tuple) else "a number"
        raise ConfigError(f"DoorConfig.{name} = {value!r} is not {kind}") from exc


def _check(name: str, value: float | tuple[float, ...]) -> None:
    r = RANGES[name]
    if not r.contains(value):
        raise ConfigError(f"DoorConfig.{name} = {value} is outside its range {r}")


RANGES: Mapping[str, ParamRange] = MappingProxyType(
    {f.name: f.metadata["range"] for f in fields(DoorConfig)}
)
"""Range and unit of every :class:`DoorConfig` field, in declaration order."""
