"""MicrowaveConfig: seeded draws within documented ranges, overrides, typed errors."""

import pytest

from dele_wbc.errors import ConfigError
from dele_wbc.tasks.microwave.config import RANGES, MicrowaveConfig


def test_seeded_draws_are_deterministic_and_in_range():
    a, b = MicrowaveConfig.sample(3), MicrowaveConfig.sample(3)
    assert a == b
    assert a != MicrowaveConfig.sample(4)
    for seed in range(20):
        c = MicrowaveConfig.sample(seed)
        for name, r in RANGES.items():
            assert r.contains(getattr(c, name)), (seed, name)


def test_an_override_leaves_the_other_draws_alone():
    a = MicrowaveConfig.sample(7)
    b = MicrowaveConfig.sample(7, catch_spring=1000.0)
    assert b.catch_spring == 1000.0
    assert {n: getattr(a, n) for n in RANGES if n != "catch_spring"} == {
        n: getattr(b, n) for n in RANGES if n != "catch_spring"
    }


def test_every_field_has_a_range_and_a_unit():
    assert set(RANGES) == set(MicrowaveConfig.__dataclass_fields__)
    assert all(r.unit for r in RANGES.values())
    assert str(RANGES["package_mass"]) == "[0.08, 0.12] kg"


def test_bad_overrides_name_the_field_and_its_range():
    with pytest.raises(
        ConfigError, match=r"MicrowaveConfig.catch_spring = 5000.0 is outside its range \[800.0, 1400.0\]"
    ):
        MicrowaveConfig.sample(0, catch_spring=5000.0)
    with pytest.raises(ConfigError, match="unknown MicrowaveConfig field 'door_colour'"):
        MicrowaveConfig.sample(0, door_colour=1.0)
    with pytest.raises(ConfigError, match="package_rgb"):
        MicrowaveConfig(package_rgb=(2.0, 0.0, 0.0))
    with pytest.raises(ConfigError, match="is not a number"):
        MicrowaveConfig(door_mass="heavy")
