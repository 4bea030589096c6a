"""The Pepsi task as a :class:`~dele_wbc.tasks.task_env.Task`, and ``PepsiEnv``.

``make_env("pepsi")`` builds a :class:`~dele_wbc.tasks.task_env.TaskEnv` with
:data:`PEPSI_TASK`: the robot's spec plus :func:`~.scene.add_fridge`, the robot
started at ``(robot_start_x, robot_start_y, robot_start_yaw)``, the five stages
of :mod:`.monitor` fed with :func:`~.state.pepsi_state` at every monitored step.
The cabinet (``pepsi_fridge*``: walls, roof, floor and shelves; static), the
door with its handle and rail, and the cans (moving, tracked at each plan) are
handed to the controller as obstacles, so no chunk drives a link into them; the
hands may touch the door and the target can (``HAND_CONTACTS``).

``info`` adds the privileged state for experts and monitors (never for a
learned policy): ``pepsi`` (:class:`~.state.PepsiState`) and ``pepsi_config``.
Monitor thresholds are overridden with ``monitor_overrides`` (fields of
:class:`~.monitor.PepsiMonitorConfig`); every other keyword is a
:class:`~.config.PepsiConfig` field.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import mujoco

from ...controller.obstacles import Obstacle
from ...robot import RobotModel
from ..params import override_config
from ..task import Task
from ..task_env import TaskEnv
from .config import PepsiConfig
from .monitor import PepsiMonitorConfig, pepsi_monitor
from .scene import add_fridge
from .state import pepsi_ids, pepsi_state

__all__ = ["INSTRUCTION", "PEPSI_TASK", "PepsiEnv"]

INSTRUCTION = "take the Pepsi can out of the fridge"


def _build_scene(spec, config: PepsiConfig) -> None:
    add_fridge(spec, config)


def _make_monitor(config: PepsiConfig, overrides: Mapping[str, Any], robot: RobotModel):
    return pepsi_monitor(override_config(PepsiMonitorConfig(), **overrides))


def _resolve_ids(env):
    return pepsi_ids(env.model, env.robot, env.config)


def _monitor_state(env):
    return pepsi_state(env.model, env.data, env.task_ids)


KEEPOUT_HALF = (0.70, 0.40, 0.15)
"""Half sizes of the chassis keep-out box [m] (see :func:`door_keepout`)."""
KEEPOUT_LEFT = 0.23
"""The keep-out's left face lies this far left (+y) of the hinge axis [m]."""


OBSTACLE_PREFIXES = ("pepsi_fridge", "pepsi_door", "pepsi_handle", "pepsi_can")
"""The fridge (static), its door with the handle and the rail, and the cans (moving): the
whole robot keeps off them."""
HAND_CONTACTS = ("pepsi_door", "pepsi_handle", "pepsi_can_target")
"""What the hands are meant to touch: the door they pull and push, the can they take; the
other cans keep the hands off too."""


def door_keepout(model: mujoco.MjModel) -> tuple[Obstacle, ...]:
    """A box the chassis keeps out of: the part of the door's swing beside the robot.

    The door opens towards the robot and its free edge passes the chassis' front
    right corner (about 7 cm clear at 65 degrees from the start pose); a chassis
    that drifts right while the hand pulls the door (the QP's easiest way to
    reach a bar swinging towards it) is struck by it. The box spans 0.7 m either
    side of x = hinge_x - 0.4 and, in y, everything right of ``KEEPOUT_LEFT``
    left of the hinge axis, so the chassis' right side stays where the door's
    free edge does not pass beyond 55 degrees. It holds the chassis only: the
    hands and arms work the door. Built from the compiled model (the door
    body's position), as :class:`Task` ``extra_obstacles`` asks.
    """
    hinge = model.body("pepsi_door").pos
    y_max = float(hinge[1]) + KEEPOUT_LEFT
    centre = (float(hinge[0]) - 0.4, y_max - KEEPOUT_HALF[1], KEEPOUT_HALF[2])
    return (Obstacle("pepsi_keepout", centre, KEEPOUT_HALF, groups=("chassis",)),)


def _privileged_info(env) -> dict:
    return {"pepsi": pepsi_state(env.model, env.data, env.task_ids), "pepsi_config": env.config}


PEPSI_TASK = Task(
    name="pepsi",
    instruction=INSTRUCTION,
    config_type=PepsiConfig,
    build_scene=_build_scene,
    make_monitor=_make_monitor,
    monitor_state=_monitor_state,
    privileged_info=_privileged_info,
    resolve_ids=_resolve_ids,
    obstacle_prefixes=OBSTACLE_PREFIXES,
    hand_contacts=HAND_CONTACTS,
    extra_obstacles=door_keepout,
    overview_eye=(-0.6, 1.3, 2.3),
    overview_target=(0.8, -0.25, 0.9),
    overview_fovy=55.0,
)
"""The Pepsi retrieval task's description for :class:`TaskEnv`."""


class PepsiEnv(TaskEnv):
    """``TaskEnv(PEPSI_TASK, ...)``; keywords as :class:`TaskEnv`'s (``monitor_overrides``:
    :class:`PepsiMonitorConfig` fields), task overrides as :class:`PepsiConfig` fields."""

    def __init__(self, seed: int | None = None, **kwargs: Any) -> None:
        super().__init__(PEPSI_TASK, seed=seed, **kwargs)
