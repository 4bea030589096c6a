"""The door task: a push door with a lever handle and a latch bolt (DESIGN section 8).

- :mod:`.config`: :class:`DoorConfig`, every parameter with its range, seeded sampling.
- :mod:`.scene`: :func:`add_door` and :func:`configure_physics` on an ``MjSpec``;
  :func:`door_scene_spec` for a door-only scene.
- :mod:`.state`: :func:`door_state` and :func:`contacts_with` for monitors.
"""

from .config import LATCH_ENGAGEMENT, LEVER_RANGE, RANGES, DoorConfig, ParamRange
from .scene import HINGE_RANGE, add_door, configure_physics, door_scene_spec
from .state import (
    LATCHED_MAX_DOOR_ANGLE,
    Contact,
    DoorIds,
    DoorModelError,
    DoorState,
    contacts_with,
    door_ids,
    door_state,
    geoms_with_prefix,
)

__all__ = [
    "HINGE_RANGE",
    "LATCHED_MAX_DOOR_ANGLE",
    "LATCH_ENGAGEMENT",
    "LEVER_RANGE",
    "RANGES",
    "Contact",
    "DoorConfig",
    "DoorIds",
    "DoorModelError",
    "DoorState",
    "ParamRange",
    "add_door",
    "configure_physics",
    "contacts_with",
    "door_ids",
    "door_scene_spec",
    "door_state",
    "geoms_with_prefix",
]
