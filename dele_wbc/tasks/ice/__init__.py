"""The add-ice task: "add ice to the cup".

- :mod:`.config`: :class:`IceConfig`, every parameter with its range, seeded sampling.
- :mod:`.scene`: :func:`add_ice` on an ``MjSpec`` (counter, ice bin with a hinged
  lid, loose cubes, scoop, cup); :func:`ice_scene_spec` for a scene without the robot.
- :mod:`.cubes`: the ice cubes, chamfered convex meshes, and :func:`~.cubes.add_cubes`.
- :mod:`.state`: :func:`ice_state`, what the stages read.
- :mod:`.monitor`: the six ordered stages and the unsafe rules on a ``StageMonitor``.
- :mod:`.env`: :data:`ICE_TASK` and ``IceEnv`` (imported lazily: it pulls in the controller).
"""

from .config import RANGES, IceConfig
from .monitor import STAGE_NAMES, IceMonitorConfig, ice_monitor, ice_stages
from .scene import CUBE_COUNT, add_ice, ice_scene_spec
from .state import IceIds, IceModelError, IceState, ice_ids, ice_state

__all__ = [
    "CUBE_COUNT",
    "RANGES",
    "STAGE_NAMES",
    "IceConfig",
    "IceIds",
    "IceModelError",
    "IceMonitorConfig",
    "IceState",
    "add_ice",
    "ice_ids",
    "ice_monitor",
    "ice_scene_spec",
    "ice_stages",
    "ice_state",
]
