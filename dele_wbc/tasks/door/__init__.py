"""The door task: "open the door", a push door with a lever handle and a latch bolt.

- :mod:`.config`: :class:`DoorConfig`, every parameter with its range, seeded sampling.
- :mod:`.scene`: :func:`add_door` on an ``MjSpec`` (wall, frame, leaf, lever, latch,
  closer); :func:`door_scene_spec` for a door-only scene.
- :mod:`.state`: :func:`door_state`, what the stages read (angles, latch).
- :mod:`.monitor`, :mod:`.monitor_config`: the four ordered stages and the unsafe rules
  on a ``StageMonitor``, and their thresholds.
- :mod:`.env`: :data:`~.env.DOOR_TASK` and ``DoorEnv`` (imported lazily: it pulls in
  the controller).
"""

from .config import LATCH_ENGAGEMENT, LEVER_RANGE, RANGES, DoorConfig
from .scene import HINGE_RANGE, add_door, door_scene_spec
from .state import (
    LATCHED_MAX_DOOR_ANGLE,
    DoorIds,
    DoorModelError,
    DoorState,
    door_ids,
    door_state,
)

__all__ = [
    "HINGE_RANGE",
    "LATCHED_MAX_DOOR_ANGLE",
    "LATCH_ENGAGEMENT",
    "LEVER_RANGE",
    "RANGES",
    "DoorConfig",
    "DoorIds",
    "DoorModelError",
    "DoorState",
    "add_door",
    "door_ids",
    "door_scene_spec",
    "door_state",
]
