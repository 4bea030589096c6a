"""The microwave popcorn task as a :class:`~dele_wbc.tasks.task_env.Task`, and ``MicrowaveEnv``.

``make_env("microwave")`` builds a :class:`~dele_wbc.tasks.task_env.TaskEnv`
with :data:`MICROWAVE_TASK`: the robot's spec plus :func:`~.scene.add_microwave`,
the robot started at ``(robot_start_x, robot_start_y, robot_start_yaw)``, the
five stages of :mod:`.monitor` fed with :func:`~.state.microwave_state` at
every monitored step. The counter, the cabinet's shell and the control panel
(static), the door, the button, the turntable and the package (moving) are the
controller's obstacles; the hands may touch the parts they work
(``HAND_CONTACTS``).

The appliance's electronics (:mod:`.appliance`) run at the monitor's rate: the
task's ``monitor_state`` reads the button's travel and the catch, advances the
heating state machine and writes its outputs (turntable motor, lamp, cavity
light) before it hands the state to the monitor. The layer has no per-step hook
for a task's own devices; this is the one place that runs at every monitored
step (a ``Task.on_step`` the layer could absorb).

``info`` adds the privileged state for experts and monitors (never for a
learned policy): ``microwave`` (:class:`~.state.MicrowaveState`) and
``microwave_config``. Monitor thresholds are overridden with
``monitor_overrides`` (fields of :class:`~.monitor.MicrowaveMonitorConfig`);
every other keyword is a :class:`~.config.MicrowaveConfig` field.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ...robot import RobotModel
from ..params import override_config
from ..task import Task
from ..task_env import TaskEnv
from .appliance import ApplianceIds, MicrowaveElectronics, appliance_ids, apply_outputs
from .config import MicrowaveConfig
from .monitor import MicrowaveMonitorConfig, microwave_monitor
from .scene import HAND_CONTACTS, OBSTACLE_PREFIXES, add_microwave, button_params
from .state import MicrowaveIds, MicrowaveState, microwave_ids, microwave_state

__all__ = ["INSTRUCTION", "MICROWAVE_TASK", "MicrowaveEnv", "MicrowaveRuntime"]

INSTRUCTION = "put the popcorn in the microwave and start it"


@dataclass(frozen=True)
class MicrowaveRuntime:
    """What one reset resolves (``env.task_ids``): the scene's ids and the appliance's electronics."""

    ids: MicrowaveIds
    outputs: ApplianceIds
    electronics: MicrowaveElectronics


def _make_monitor(config: MicrowaveConfig, overrides: Mapping[str, Any], robot: RobotModel):
    return microwave_monitor(override_config(MicrowaveMonitorConfig(), **overrides))


def _resolve_ids(env) -> MicrowaveRuntime:
    electronics = MicrowaveElectronics(button_params(env.config).press_threshold)
    runtime = MicrowaveRuntime(microwave_ids(env.model, env.robot, env.config), appliance_ids(env.model), electronics)
    apply_outputs(env.model, env.data, runtime.outputs, False)
    return runtime


def _monitor_state(env) -> MicrowaveState:
    """The state after advancing the electronics to ``env.data.time`` (module docstring)."""
    rt: MicrowaveRuntime = env.task_ids
    ids = rt.ids
    door = microwave_state(env.model, env.data, ids, rt.electronics.heating)
    heating = rt.electronics.update(float(env.data.time), door.button_travel, door.catch_engaged)
    apply_outputs(env.model, env.data, rt.outputs, heating)
    return microwave_state(env.model, env.data, ids, heating) if heating != door.heating else door


def _privileged_info(env) -> dict:
    rt: MicrowaveRuntime = env.task_ids
    return {
        "microwave": microwave_state(env.model, env.data, rt.ids, rt.electronics.heating),
        "microwave_config": env.config,
    }


MICROWAVE_TASK = Task(
    name="microwave",
    instruction=INSTRUCTION,
    config_type=MicrowaveConfig,
    build_scene=add_microwave,
    make_monitor=_make_monitor,
    monitor_state=_monitor_state,
    privileged_info=_privileged_info,
    resolve_ids=_resolve_ids,
    obstacle_prefixes=OBSTACLE_PREFIXES,
    hand_contacts=HAND_CONTACTS,
    overview_eye=(-0.3, -1.3, 1.9),
    overview_target=(0.7, 0.0, 0.95),
    overview_fovy=55.0,
)
"""The microwave popcorn task's description for :class:`TaskEnv`."""


class MicrowaveEnv(TaskEnv):
    """``TaskEnv(MICROWAVE_TASK, ...)``; keywords as :class:`TaskEnv`'s (``monitor_overrides``:
    :class:`~.monitor.MicrowaveMonitorConfig` fields), task overrides as
    :class:`~.config.MicrowaveConfig` fields."""

    def __init__(self, seed: int | None = None, **kwargs: Any) -> None:
        super().__init__(MICROWAVE_TASK, seed=seed, **kwargs)

    @property
    def microwave_config(self) -> MicrowaveConfig:
        """This reset's config."""
        return self.config
