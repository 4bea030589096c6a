"""``DoorEnv``: the door task (DESIGN section 8) on :class:`~dele_wbc.tasks.task_env.TaskEnv`.

:data:`DOOR_TASK` is what the door supplies: :class:`~.config.DoorConfig`, the
scene (:func:`~.scene.add_door`), the robot's seeded start offset, the four
stages of :mod:`.monitor` fed with the door's state and the robot-door contacts
at every monitored step, and the privileged info (``door``: the
:class:`~.state.DoorState`, ``door_config``, ``contacts``: robot-door contacts)
for experts and monitors only. The wall and the door frame are handed to the
controller as static obstacles, so no chunk can drive the robot into them, and
so is the closed leaf for the chassis, torso and head (only the hands open it).

Everything else (the chunk pipeline, observation, cameras, video, step records,
faults and holds, the reward) is :class:`TaskEnv`'s; see its module docstring.
The instruction is "open the door".
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields
from typing import Any

from ...actions import ActionSpec
from ...controller import ControllerConfig
from ...controller.obstacles import rest_pose_obstacle
from ...errors import ConfigError
from ...robot import RobotModel
from ..contacts import contacts_with, geoms_with_prefix
from ..task_env import Task, TaskEnv
from .config import DoorConfig
from .monitor import DoorSnapshot, HandRoles, MonitorConfig, door_stage_monitor
from .scene import add_door
from .state import door_ids, door_state

__all__ = ["CLOSED_LEAF", "DOOR_TASK", "INSTRUCTION", "OBSTACLE_PREFIXES", "OVERVIEW_CAMERA", "DoorEnv"]

INSTRUCTION = "open the door"
OBSTACLE_PREFIXES = ("door_frame", "door_wall")  # static, for the whole robot
CLOSED_LEAF = ("door_leaf_panel", "door_leaf_closed", ("chassis", "torso", "head"))
"""The leaf where it is closed, as an obstacle for the body (geom, obstacle name, groups): the
hands open the door; the base, torso and head never push on it (nor into the doorway)."""


def _robot_start(config: DoorConfig) -> tuple[float, float, float]:
    return (config.robot_start_x, config.robot_start_y, config.robot_start_yaw)


def _make_monitor(config: DoorConfig, overrides: Mapping[str, Any], robot: RobotModel):
    known = {f.name for f in fields(MonitorConfig)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ConfigError(f"unknown MonitorConfig fields {unknown}; known fields: {sorted(known)}")
    return door_stage_monitor(MonitorConfig.for_door(config, **overrides), HandRoles.of(robot))


class _DoorIds:
    """The door's ids and geom sets in one compiled scene (resolved once per reset)."""

    def __init__(self, env: TaskEnv) -> None:
        self.door = door_ids(env.model)
        self.door_geoms = geoms_with_prefix(env.model, "door_")


def _contacts(env: TaskEnv):
    return contacts_with(env.model, env.data, env.robot_geoms, env.task_ids.door_geoms)


def _monitor_state(env: TaskEnv) -> DoorSnapshot:
    return DoorSnapshot(door_state(env.model, env.data, env.task_ids.door), tuple(_contacts(env)))


def _privileged_info(env: TaskEnv) -> dict:
    return {
        "door": door_state(env.model, env.data, env.task_ids.door),
        "door_config": env.config,
        "contacts": _contacts(env),
    }


def _extra_obstacles(model) -> tuple:
    return (rest_pose_obstacle(model, *CLOSED_LEAF),)


DOOR_TASK = Task(
    name="door",
    instruction=INSTRUCTION,
    config_type=DoorConfig,
    build_scene=add_door,
    robot_start=_robot_start,
    make_monitor=_make_monitor,
    monitor_state=_monitor_state,
    privileged_info=_privileged_info,
    resolve_ids=_DoorIds,
    obstacle_prefixes=OBSTACLE_PREFIXES,
    extra_obstacles=_extra_obstacles,
    overview_eye=(-0.5, -1.4, 2.6),  # high: sees the leaf swing
    overview_target=(1.1, 0.0, 0.6),
    overview_fovy=55.0,
)
"""The door task's description for :class:`TaskEnv`."""

OVERVIEW_CAMERA = DOOR_TASK.overview_camera


class DoorEnv(TaskEnv):
    """The door task with the chunk interface; see the module docstring.

    Keywords as :class:`TaskEnv`'s; ``monitor_config`` (a :class:`MonitorConfig`) sets the
    monitor's thresholds (its ``lever_release_angle`` is each door's own); every other
    keyword is a :class:`DoorConfig` field.
    """

    def __init__(
        self,
        seed: int | None = None,
        robot: RobotModel | None = None,
        backend: str = "mink",
        controller_config: ControllerConfig | None = None,
        action_spec: ActionSpec | None = None,
        horizon: int = 60,
        n_exec: int = 30,
        image_size: tuple[int, int] | None = (96, 96),
        monitor_config: MonitorConfig | None = None,
        monitor_period: float = 0.01,
        video_fps: float | None = None,
        record_steps: bool = False,
        monitor_overrides: Mapping[str, Any] | None = None,
        **door_overrides,
    ):
        overrides = dict(monitor_overrides or {})
        if monitor_config is not None:
            overrides = {
                f.name: getattr(monitor_config, f.name)
                for f in fields(monitor_config)
                if f.name != "lever_release_angle"  # each door's own
            } | overrides
        super().__init__(
            DOOR_TASK,
            seed=seed,
            robot=robot,
            backend=backend,
            controller_config=controller_config,
            action_spec=action_spec,
            horizon=horizon,
            n_exec=n_exec,
            image_size=image_size,
            monitor_overrides=overrides,
            monitor_period=monitor_period,
            video_fps=video_fps,
            record_steps=record_steps,
            **door_overrides,
        )

    @property
    def door_config(self) -> DoorConfig:
        """This episode's door (``env.config``)."""
        return self.config

    def privileged_state(self):
        """The door's state now (:class:`~.state.DoorState`)."""
        return door_state(self.model, self.data, self.task_ids.door)
