"""The add-ice task as a :class:`~dele_wbc.tasks.task_env.Task`, and ``IceEnv``.

``make_env("ice")`` builds a :class:`~dele_wbc.tasks.task_env.TaskEnv` with
:data:`ICE_TASK`: the robot's spec plus :func:`~.scene.add_ice`, the robot
started at ``(robot_start_x, robot_start_y, robot_start_yaw)``, the six stages
of :mod:`.monitor` fed with :func:`~.state.ice_state` at every monitored step.
The counter and the bin (static), the lid, the scoop and the cup (moving) are
the controller's obstacles, the cubes are not (the scoop digs into them); the
hands may touch the lid's bar, the scoop's handle and the cup (``HAND_CONTACTS``).

``info`` adds the privileged state for experts and monitors (never for a
learned policy): ``ice`` (:class:`~.state.IceState`) and ``ice_config``.
Monitor thresholds are overridden with ``monitor_overrides`` (fields of
:class:`~.monitor.IceMonitorConfig`); every other keyword is an
:class:`~.config.IceConfig` field.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ...robot import RobotModel
from ..params import override_config
from ..task import Task
from ..task_env import TaskEnv
from .config import IceConfig
from .monitor import IceMonitorConfig, ice_monitor
from .scene import HAND_CONTACTS, OBSTACLE_PREFIXES, add_ice
from .state import IceIds, IceState, ice_ids, ice_state

__all__ = ["ICE_TASK", "INSTRUCTION", "IceEnv"]

INSTRUCTION = "add ice to the cup"


def _make_monitor(config: IceConfig, overrides: Mapping[str, Any], robot: RobotModel):
    return ice_monitor(override_config(IceMonitorConfig(), **overrides))


def _resolve_ids(env) -> IceIds:
    return ice_ids(env.model, env.robot, env.config)


def _monitor_state(env) -> IceState:
    return ice_state(env.model, env.data, env.task_ids)


def _privileged_info(env) -> dict:
    return {"ice": ice_state(env.model, env.data, env.task_ids), "ice_config": env.config}


ICE_TASK = Task(
    name="ice",
    instruction=INSTRUCTION,
    config_type=IceConfig,
    build_scene=add_ice,
    make_monitor=_make_monitor,
    monitor_state=_monitor_state,
    privileged_info=_privileged_info,
    resolve_ids=_resolve_ids,
    obstacle_prefixes=OBSTACLE_PREFIXES,
    hand_contacts=HAND_CONTACTS,
    overview_eye=(-0.4, -1.2, 1.9),
    overview_target=(0.7, 0.0, 0.9),
    overview_fovy=55.0,
)
"""The add-ice task's description for :class:`TaskEnv`."""


class IceEnv(TaskEnv):
    """``TaskEnv(ICE_TASK, ...)``; keywords as :class:`TaskEnv`'s (``monitor_overrides``:
    :class:`~.monitor.IceMonitorConfig` fields), task overrides as :class:`~.config.IceConfig` fields."""

    def __init__(self, seed: int | None = None, **kwargs: Any) -> None:
        super().__init__(ICE_TASK, seed=seed, **kwargs)
