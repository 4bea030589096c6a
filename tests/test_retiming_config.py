"""Tests of dele_wbc.retiming.config: RetimingConfig refuses out-of-range settings."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest
from config_helpers import ANY_VALUES, NOTHING_VALID, TYPICAL_BAD, anything, assert_named
from hypothesis import given
from hypothesis import strategies as st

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


FIELDS = tuple(f.name for f in fields(RetimingConfig))


def build(name):
    return lambda value: RetimingConfig(**{name: value})


@pytest.mark.parametrize("name", FIELDS)
def test_every_field_is_checked_and_named(name):
    assert assert_named(build(name), "RetimingConfig", name, NOTHING_VALID)
    for value in TYPICAL_BAD:
        assert_named(build(name), "RetimingConfig", name, value)


@ANY_VALUES
@given(name=st.sampled_from(FIELDS), value=anything())
def test_any_value_of_any_field_is_accepted_or_a_config_error_naming_it(name, value):
    assert_named(build(name), "RetimingConfig", name, value)


def test_a_string_scale_is_a_config_error_and_ints_keep_their_values():
    with pytest.raises(ConfigError, match=r"^RetimingConfig\.velocity_scale = 'x' is not a number$"):
        RetimingConfig(velocity_scale="x")
    with pytest.raises(
        ConfigError, match=r"^RetimingConfig\.velocity_scale = 0\.0 is outside its range \(0\.0, 1\.0\]$"
    ):
        RetimingConfig(velocity_scale=0.0)
    config = RetimingConfig(velocity_scale=1, check_rate=500, gridpoints_per_step=np.int64(3))
    assert type(config.velocity_scale) is float and config.velocity_scale == 1.0 and config.check_rate == 500.0
    assert type(config.gridpoints_per_step) is int and config.gridpoints_per_step == 3
    assert RetimingConfig() == RetimingConfig(2, 1.0, 1.0, 0.02, 1e-6, 6, 500.0, 0.01, 500.0)
