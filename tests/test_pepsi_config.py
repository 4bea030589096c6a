"""Tests of the Pepsi config: documented ranges, seeded draws, typed override errors."""

from __future__ import annotations

import math

import pytest

from dele_wbc.errors import ConfigError
from dele_wbc.tasks.pepsi import RANGES, PepsiConfig
from dele_wbc.tasks.pepsi.config import CAN_HALF_HEIGHT, CAN_RADIUS


def test_nominal_config_lies_in_its_ranges():
    config = PepsiConfig()
    for name, r in RANGES.items():
        assert r.contains(getattr(config, name)), name
    assert config.hinge_y == pytest.approx(config.fridge_y - config.door_width / 2)


def test_can_is_a_66_by_122_mm_cylinder_and_the_target_is_blue():
    assert 2 * CAN_RADIUS == pytest.approx(0.066) and 2 * CAN_HALF_HEIGHT == pytest.approx(0.122)
    lo, hi = RANGES["target_rgb"].low, RANGES["target_rgb"].high
    assert lo[2] > hi[0] and lo[2] > hi[1]  # blue dominates every drawn target colour
    for other in ("back_rgb", "right_rgb"):  # never blue
        lo, hi = RANGES[other].low, RANGES[other].high
        assert hi[2] < max(lo[0], lo[1])
    assert RANGES["can_mass"].low <= 0.35 <= RANGES["can_mass"].high


def test_same_seed_same_config_and_overrides_do_not_shift_other_draws():
    a, b = PepsiConfig.sample(7), PepsiConfig.sample(7)
    assert a == b
    c = PepsiConfig.sample(7, seal_moment=12.5)
    assert c.seal_moment == 12.5
    assert c.door_width == a.door_width and c.target_depth == a.target_depth
    assert PepsiConfig.sample(8) != a


def test_every_draw_lies_in_its_range():
    for seed in range(20):
        config = PepsiConfig.sample(seed)
        for name, r in RANGES.items():
            assert r.contains(getattr(config, name)), (seed, name)
        # the target stands a finger's width clear of the cabinet's left wall
        wall = config.fridge_y + config.door_width / 2 - 0.03
        assert wall - (config.fridge_y + config.target_offset_y) >= CAN_RADIUS + 0.03


@pytest.mark.parametrize(
    "overrides, pattern",
    [
        ({"seal_moment": 30.0}, r"PepsiConfig.seal_moment = 30.0 is outside its range \[9.0, 13.0\]"),
        ({"door_mass": "heavy"}, r"PepsiConfig.door_mass = 'heavy' is not a number"),
        ({"no_such_field": 1.0}, r"unknown PepsiConfig field 'no_such_field'"),
        ({"robot_start_yaw": math.radians(10.0)}, r"PepsiConfig.robot_start_yaw"),
    ],
)
def test_bad_overrides_raise_config_error_naming_field_and_range(overrides, pattern):
    with pytest.raises(ConfigError, match=pattern):
        PepsiConfig.sample(0, **overrides)
    if "no_such_field" not in overrides:
        with pytest.raises(ConfigError, match=pattern):
            PepsiConfig(**overrides)
