"""The Pepsi retrieval task: "take the Pepsi can out of the fridge".

- :mod:`.config`: :class:`PepsiConfig`, every parameter with its range, seeded sampling.
- :mod:`.scene`: :func:`add_fridge` on an ``MjSpec`` (cabinet, sealed door with
  a pull bar, shelves, cans); :func:`fridge_scene_spec` for a fridge-only scene.
- :mod:`.state`: :func:`pepsi_state`, what the stages read (grasps, can outside, seal).
- :mod:`.monitor`: the five ordered stages and the unsafe rules on a ``StageMonitor``.
- :mod:`.env`: :data:`~.env.PEPSI_TASK` and ``PepsiEnv`` (imported lazily: it pulls in
  the controller).
"""

from .config import CAN_HALF_HEIGHT, CAN_RADIUS, RANGES, PepsiConfig
from .monitor import STAGE_NAMES, PepsiMonitorConfig, pepsi_monitor, pepsi_stages
from .scene import add_fridge, fridge_scene_spec, interior_box
from .state import PepsiIds, PepsiModelError, PepsiState, pepsi_ids, pepsi_state

__all__ = [
    "CAN_HALF_HEIGHT",
    "CAN_RADIUS",
    "RANGES",
    "STAGE_NAMES",
    "PepsiConfig",
    "PepsiIds",
    "PepsiModelError",
    "PepsiMonitorConfig",
    "PepsiState",
    "add_fridge",
    "fridge_scene_spec",
    "interior_box",
    "pepsi_ids",
    "pepsi_monitor",
    "pepsi_stages",
    "pepsi_state",
]
