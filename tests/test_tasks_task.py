"""dele_wbc.tasks.task: the default start from the config's start fields, the monitor protocol."""

from __future__ import annotations

from dataclasses import dataclass, replace

import pytest

from dele_wbc.errors import ConfigError
from dele_wbc.tasks.door import DoorConfig
from dele_wbc.tasks.door.env import DOOR_TASK
from dele_wbc.tasks.door.monitor import DoorMonitor
from dele_wbc.tasks.microwave.env import MICROWAVE_TASK
from dele_wbc.tasks.pepsi.env import PEPSI_TASK
from dele_wbc.tasks.stages import Stage, StageMonitor
from dele_wbc.tasks.task import START_FIELDS, TaskMonitor, start_from_config


def test_the_default_start_reads_the_configs_start_fields():
    config = DoorConfig(robot_start_x=0.01, robot_start_y=-0.02, robot_start_yaw=0.03)
    assert all(task.robot_start is start_from_config for task in (DOOR_TASK, MICROWAVE_TASK, PEPSI_TASK))
    assert start_from_config(config) == (0.01, -0.02, 0.03)
    assert START_FIELDS == ("robot_start_x", "robot_start_y", "robot_start_yaw")


def test_a_config_without_start_fields_needs_its_own_robot_start():
    @dataclass(frozen=True)
    class NoStart:
        width: float = 1.0

    with pytest.raises(ConfigError, match=r"NoStart has no \['robot_start_x', 'robot_start_y', 'robot_start_yaw'\]"):
        replace(DOOR_TASK, config_type=NoStart)
    task = replace(DOOR_TASK, config_type=NoStart, robot_start=lambda config: (0.0, 0.0, 0.0))
    assert task.robot_start(NoStart()) == (0.0, 0.0, 0.0)


def test_stage_monitors_are_task_monitors_and_other_objects_are_not(robot):
    assert isinstance(StageMonitor([Stage("a", bool)], budget_s=1.0), TaskMonitor)
    assert isinstance(DoorMonitor(robot=robot), TaskMonitor)
    assert not isinstance(object(), TaskMonitor)
