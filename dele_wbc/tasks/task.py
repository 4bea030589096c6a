"""``Task``: what one task supplies to the task environment, and what its monitor must provide.

A task module defines one :class:`Task` instance: its config type (fields with
ranges, drawn per seed), its scene, its monitor and the state the monitor
reads, its privileged info, and optionally its start, obstacles, ids, overview
camera and observation extras. :class:`~dele_wbc.tasks.task_env.TaskEnv`
builds the rest. The recipe for a new task is ``docs/task_layer.md``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import gymnasium as gym
import mujoco

from ..errors import ConfigError
from ..robot import RobotModel
from .stages import MonitorStatus

if TYPE_CHECKING:
    from .task_env import TaskEnv

__all__ = ["START_FIELDS", "Task", "TaskMonitor", "start_from_config"]

START_FIELDS = ("robot_start_x", "robot_start_y", "robot_start_yaw")
"""The config fields a task's default :attr:`Task.robot_start` reads: the chassis start [m, m, rad]."""


def start_from_config(config: Any) -> tuple[float, float, float]:
    """The chassis start ``(x, y, yaw)`` from the config's :data:`START_FIELDS`."""
    x, y, yaw = (getattr(config, name) for name in START_FIELDS)
    return (x, y, yaw)


@runtime_checkable
class TaskMonitor(Protocol):
    """What :class:`~dele_wbc.tasks.task_env.TaskEnv` asks of a task's monitor (a
    :class:`~dele_wbc.tasks.stages.StageMonitor` is one).

    ``update`` is called every ``monitor_period`` of simulated time with the task's
    ``monitor_state(env)``; the environment reads the stages, success, the ending and
    the budget from the status it returns.
    """

    @property
    def stage_names(self) -> Sequence[str]:
        """Names of stages 1..K, in order."""

    @property
    def num_stages(self) -> int:
        """K."""

    @property
    def status(self) -> MonitorStatus:
        """The status after the last update."""

    def reset(self, start_time: float = 0.0) -> None:
        """Start a trial at simulated time ``start_time`` [s]."""

    def update(self, sim_time: float, state: Any) -> MonitorStatus:
        """Advance to ``sim_time`` [s] with the task's state there."""


@dataclass(frozen=True)
class Task:
    """What one task supplies to :class:`~dele_wbc.tasks.task_env.TaskEnv` (a task module defines one instance).

    Attributes:
        name: the registry's name ("door").
        instruction: the language instruction in every observation.
        config_type: the task's config dataclass, with ``sample(seed, **overrides)``
            raising ConfigError for an unknown field or a value outside its range.
        build_scene: ``(spec, config) -> None``: add the task's bodies, lights and
            cameras to the robot's spec (floor, physics options and the overview
            camera are added by the environment).
        make_monitor: ``(config, monitor_overrides, robot) -> monitor``, a
            :class:`TaskMonitor`; the task's monitor config takes the overrides with
            :func:`~dele_wbc.tasks.params.override_config`, so an unknown or bad one
            raises ConfigError naming ``Class.field``.
        monitor_state: ``env -> state``, what the monitor reads now.
        privileged_info: ``env -> dict`` merged into ``info`` (values compare by value).
        robot_start: ``config -> (x, y, yaw)``, the chassis start [m, m, rad]; by
            default the config's :data:`START_FIELDS` (:func:`start_from_config`).
        resolve_ids: ``env -> ids`` resolved once per reset, as ``env.task_ids``.
        obstacle_prefixes: the scene's geoms handed to the controller as obstacles
            (primitive shapes; static ones fixed, moving ones tracked at each plan).
        hand_contacts: the prefixes of those the hands are meant to touch (the
            parts they grasp, turn or push): every other robot geom keeps the margin
            from them, the hands may touch them.
        extra_obstacles: ``model -> tuple[Obstacle, ...]``, further obstacles (a closed
            leaf for the body, say), after the static ones.
        overview_eye, overview_target, overview_fovy: the video camera [m, m, deg].
        observation_extras: ``env -> dict`` added to the observation, with
            ``extra_spaces`` their spaces.
    """

    name: str
    instruction: str
    config_type: type
    build_scene: Callable[[mujoco.MjSpec, Any], None]
    make_monitor: Callable[[Any, Mapping[str, Any], RobotModel], TaskMonitor]
    monitor_state: Callable[[TaskEnv], Any]
    privileged_info: Callable[[TaskEnv], dict]
    robot_start: Callable[[Any], tuple[float, float, float]] = start_from_config
    resolve_ids: Callable[[TaskEnv], Any] | None = None
    obstacle_prefixes: tuple[str, ...] = ()
    hand_contacts: tuple[str, ...] = ()
    extra_obstacles: Callable[[mujoco.MjModel], tuple] | None = None
    overview_eye: tuple[float, float, float] = (-0.5, -1.4, 2.6)
    overview_target: tuple[float, float, float] = (1.1, 0.0, 0.6)
    overview_fovy: float = 55.0
    observation_extras: Callable[[TaskEnv], dict] | None = None
    extra_spaces: Mapping[str, gym.Space] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.robot_start is start_from_config:
            names = {f.name for f in fields(self.config_type)}
            missing = [name for name in START_FIELDS if name not in names]
            if missing:
                raise ConfigError(
                    f"task {self.name!r}: {self.config_type.__name__} has no {missing}; "
                    "declare the start fields or give the Task a robot_start"
                )

    @property
    def overview_camera(self) -> str:
        """Name of the overview camera in the scene."""
        return f"{self.name}_overview"
