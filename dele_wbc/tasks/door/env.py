"""``DoorEnv``: the door task on :class:`~dele_wbc.tasks.task_env.TaskEnv`.

:data:`DOOR_TASK` is what the door supplies: :class:`~.config.DoorConfig`, the
scene (:func:`~.scene.add_door`), the robot's seeded start offset (the config's
start fields), the four stages of :mod:`.monitor` fed with the door's state and
the robot-door contacts at every monitored step (thresholds: a
:class:`~.monitor_config.MonitorConfig` with the door's own lever release angle,
overridden by ``monitor_overrides``), and the privileged info (``door``: the
:class:`~.state.DoorState`, ``door_config``, ``contacts``: robot-door contacts)
for experts and monitors only. The wall and the door frame are handed to the
controller as static obstacles, the leaf and the lever as moving ones (tracked
at each plan; the hands may touch them), so no chunk can drive a link into them;
and the closed leaf is a static one for the chassis, torso and head (only the
hands open it).

Everything else (the chunk pipeline, observation, cameras, video, step records,
faults and holds, the reward) is :class:`TaskEnv`'s; see its module docstring.
The instruction is "open the door".
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ...controller.obstacles import rest_pose_obstacle
from ...robot import RobotModel
from ..contacts import contacts_with, geoms_with_prefix
from ..params import override_config
from ..safety import safety_ids, safety_reading
from ..task import Task
from ..task_env import TaskEnv
from .config import DoorConfig
from .monitor import DoorSnapshot, HandRoles, door_stage_monitor
from .monitor_config import MonitorConfig
from .scene import add_door
from .state import door_ids, door_state

__all__ = [
    "CLOSED_LEAF",
    "DOOR_TASK",
    "HAND_CONTACTS",
    "INSTRUCTION",
    "OBSTACLE_PREFIXES",
    "OVERVIEW_CAMERA",
    "DoorEnv",
]

INSTRUCTION = "open the door"
OBSTACLE_PREFIXES = ("door_frame", "door_wall", "door_leaf", "door_lever")
"""The frame and the wall (static), the leaf and the lever (moving): the whole robot keeps off them."""
HAND_CONTACTS = ("door_leaf", "door_lever")
"""What the hands are meant to touch: the lever they turn, the leaf they push."""
CLOSED_LEAF = ("door_leaf_panel", "door_leaf_closed", ("chassis", "torso", "head"))
"""The leaf where it is closed, as an obstacle for the body (geom, obstacle name, groups): the
hands open the door; the base, torso and head never push on it (nor into the doorway)."""


PUSHABLE = ("door_leaf",)
"""What a link other than a hand may push (the shared strike rule leaves it out): the leaf."""


def _make_monitor(config: DoorConfig, overrides: Mapping[str, Any], robot: RobotModel):
    return door_stage_monitor(override_config(MonitorConfig.of_door(config), **overrides), HandRoles.of(robot))


class _DoorIds:
    """The door's ids and geom sets in one compiled scene (resolved once per reset)."""

    def __init__(self, env: TaskEnv) -> None:
        self.door = door_ids(env.model)
        self.door_geoms = geoms_with_prefix(env.model, "door_")
        self.safety = safety_ids(env.model, env.robot, pushable=PUSHABLE)


def _contacts(env: TaskEnv):
    return contacts_with(env.model, env.data, env.robot_geoms, env.task_ids.door_geoms)


def _monitor_state(env: TaskEnv) -> DoorSnapshot:
    ids = env.task_ids
    return DoorSnapshot(
        door_state(env.model, env.data, ids.door),
        tuple(_contacts(env)),
        safety_reading(env.model, env.data, ids.safety),
    )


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
    make_monitor=_make_monitor,
    monitor_state=_monitor_state,
    privileged_info=_privileged_info,
    resolve_ids=_DoorIds,
    obstacle_prefixes=OBSTACLE_PREFIXES,
    hand_contacts=HAND_CONTACTS,
    extra_obstacles=_extra_obstacles,
    overview_eye=(-0.5, -1.4, 2.6),  # high: sees the leaf swing
    overview_target=(1.1, 0.0, 0.6),
    overview_fovy=55.0,
)
"""The door task's description for :class:`TaskEnv`."""

OVERVIEW_CAMERA = DOOR_TASK.overview_camera


class DoorEnv(TaskEnv):
    """``TaskEnv(DOOR_TASK, ...)``; keywords as :class:`TaskEnv`'s (``monitor_overrides``:
    :class:`MonitorConfig` fields), task overrides as :class:`DoorConfig` fields."""

    def __init__(self, seed: int | None = None, **kwargs: Any) -> None:
        super().__init__(DOOR_TASK, seed=seed, **kwargs)

    @property
    def door_config(self) -> DoorConfig:
        """This episode's door (``env.config``)."""
        return self.config

    def privileged_state(self):
        """The door's state now (:class:`~.state.DoorState`)."""
        return door_state(self.model, self.data, self.task_ids.door)
