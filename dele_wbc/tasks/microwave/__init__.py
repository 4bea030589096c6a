"""The microwave popcorn task: "put the popcorn in the microwave and start it".

- :mod:`.config`: :class:`MicrowaveConfig`, every parameter with its range, seeded sampling.
- :mod:`.scene`: :func:`add_microwave` on an ``MjSpec`` (counter, cabinet, hinged
  door with a recessed grip and a catch, turntable, lamp, start button, package);
  :func:`microwave_scene_spec` for a scene without the robot.
- :mod:`.appliance`: the heating state machine (the appliance's electronics) and its outputs.
- :mod:`.state`: :func:`microwave_state`, what the stages read.
- :mod:`.monitor`: the five ordered stages and the unsafe rules on a ``StageMonitor``.
- :mod:`.env`: :data:`MICROWAVE_TASK` and ``MicrowaveEnv`` (imported lazily: it
  pulls in the controller).
"""

from .appliance import MicrowaveElectronics, apply_outputs
from .config import RANGES, MicrowaveConfig
from .monitor import STAGE_NAMES, MicrowaveMonitorConfig, microwave_monitor, microwave_stages
from .scene import add_microwave, microwave_scene_spec
from .state import MicrowaveIds, MicrowaveModelError, MicrowaveState, microwave_ids, microwave_state

__all__ = [
    "RANGES",
    "STAGE_NAMES",
    "MicrowaveConfig",
    "MicrowaveElectronics",
    "MicrowaveIds",
    "MicrowaveModelError",
    "MicrowaveMonitorConfig",
    "MicrowaveState",
    "add_microwave",
    "apply_outputs",
    "microwave_ids",
    "microwave_monitor",
    "microwave_scene_spec",
    "microwave_stages",
    "microwave_state",
]
