"""Tests of dele_wbc.actions.spec: ActionSpec's defaults and its typed errors for bad fields."""

from __future__ import annotations

import pytest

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
