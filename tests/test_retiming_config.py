"""Tests of dele_wbc.retiming.config: RetimingConfig refuses out-of-range settings."""

from __future__ import annotations

import pytest

from dele_wbc.errors import ConfigError
from dele_wbc.retiming import RetimingConfig


@pytest.mark.parametrize(
    "kwargs",
    [
        {"gridpoints_per_step": 0},
        {"velocity_scale": 0.0},
        {"acceleration_scale": 1.5},
        {"grid_margin": -0.1},
        {"check_rate": 0.0},
        {"overshoot_tolerance": 0.9},
        {"dwell_min_steps": 0},
    ],
)
def test_config_is_validated(kwargs):
    with pytest.raises(ConfigError):
        RetimingConfig(**kwargs)
