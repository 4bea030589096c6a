"""The door monitor's thresholds: validation, the door's own release angle, the grasp
and latch thresholds' defaults."""

from __future__ import annotations

import math

import pytest

from dele_wbc.errors import ConfigError
from dele_wbc.tasks.door import DoorConfig
from dele_wbc.tasks.door.monitor_config import MonitorConfig
from dele_wbc.tasks.params import override_config
from dele_wbc.tasks.safety import SafetyConfig


def test_config_validation_and_of_door():
    with pytest.raises(ConfigError):
        MonitorConfig(open_hold_s=-1.0)
    with pytest.raises(ConfigError):
        MonitorConfig(budget_s=0.0)
    with pytest.raises(ConfigError):
        MonitorConfig(max_contact_force=float("nan"))
    with pytest.raises(ConfigError):
        MonitorConfig(moving_angle=1.0, open_angle=0.5)
    with pytest.raises(ConfigError):
        MonitorConfig(grasp_hold_s=True)
    with pytest.raises(ConfigError, match=r"MonitorConfig\.safety\.strike_force \(500\.0\) exceeds max_contact_force"):
        MonitorConfig(safety=SafetyConfig(strike_force=500.0))
    with pytest.raises(ConfigError, match=r"MonitorConfig\.safety = 50\.0 is not a SafetyConfig"):
        MonitorConfig(safety=50.0)
    with pytest.raises(ConfigError, match=r"MonitorConfig\.grasp_force = 40\.0 is outside its range \[0\.0, 30\.0\] N"):
        MonitorConfig(grasp_force=40.0)
    cfg = override_config(MonitorConfig.of_door(DoorConfig(latch_travel=0.025)), budget_s=60)
    assert cfg.lever_release_angle == pytest.approx(DoorConfig(latch_travel=0.025).lever_release_angle)
    assert cfg.budget_s == 60.0 and isinstance(cfg.budget_s, float)


def test_grasp_and_latch_thresholds():
    cfg = MonitorConfig()
    assert cfg.grasp_force == 5.0
    assert cfg.grasp_max_angle == pytest.approx(math.radians(20.0))
    assert cfg.bolt_push_tolerance == 0.002
    with pytest.raises(ConfigError):
        MonitorConfig(grasp_force=-1.0)
