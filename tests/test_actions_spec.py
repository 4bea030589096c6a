"""Tests of dele_wbc.actions.spec: ActionSpec's defaults and its typed errors for bad fields."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest
from config_helpers import ANY_VALUES, NOTHING_VALID, TYPICAL_BAD, anything, assert_named
from hypothesis import given
from hypothesis import strategies as st

from dele_wbc.actions import (
    ActionSpec,
    DeltaMode,
)
from dele_wbc.errors import ConfigError


def test_spec_defaults():
    spec = ActionSpec()
    assert spec.max_translation == 0.05 and spec.max_rotation == 0.5
    assert spec.on_violation == "reject" and spec.strict_gripper is True
    assert spec.gripper_threshold == 0.5 and spec.delta_mode is DeltaMode.INCREMENTAL
    assert spec.max_horizon == 1000


def test_spec_accepts_mode_string():
    assert ActionSpec(delta_mode="ee_frame").delta_mode is DeltaMode.EE_FRAME
    assert DeltaMode("chunk_relative") is DeltaMode.CHUNK_RELATIVE


@pytest.mark.parametrize(
    "field, value",
    [
        ("max_translation", 0.0),
        ("max_translation", -0.1),
        ("max_translation", float("nan")),
        ("max_translation", "0.05"),
        ("max_rotation", 0.0),
        ("max_rotation", 4.0),
        ("max_rotation", float("inf")),
        ("max_rotation", True),
        ("on_violation", "warn"),
        ("strict_gripper", "yes"),
        ("gripper_threshold", float("nan")),
        ("delta_mode", "world"),
        ("max_horizon", 0),
        ("max_horizon", 2.5),
        ("max_horizon", True),
    ],
)
def test_spec_rejects_bad_fields(field, value):
    with pytest.raises(ConfigError, match=field):
        ActionSpec(**{field: value})


FIELDS = tuple(f.name for f in fields(ActionSpec))


def build(name):
    return lambda value: ActionSpec(**{name: value})


@pytest.mark.parametrize("name", FIELDS)
def test_every_field_is_checked_and_named(name):
    assert assert_named(build(name), "ActionSpec", name, NOTHING_VALID)
    for value in TYPICAL_BAD:
        assert_named(build(name), "ActionSpec", name, value)


@ANY_VALUES
@given(name=st.sampled_from(FIELDS), value=anything())
def test_any_value_of_any_field_is_accepted_or_a_config_error_naming_it(name, value):
    assert_named(build(name), "ActionSpec", name, value)


def test_valid_values_are_stored_as_before():
    spec = ActionSpec(
        max_translation=float("inf"), max_rotation=1, strict_gripper=np.bool_(False), max_horizon=np.int64(5)
    )
    assert spec.max_translation == float("inf") and type(spec.max_rotation) is float and spec.max_rotation == 1.0
    assert spec.strict_gripper is False and type(spec.max_horizon) is int and spec.max_horizon == 5
    assert ActionSpec(on_violation="clip").on_violation == "clip"
    with pytest.raises(ConfigError, match=r"^ActionSpec\.max_rotation = 4\.0 is outside its range \(0\.0, 3\.14"):
        ActionSpec(max_rotation=4.0)
