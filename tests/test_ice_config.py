"""IceConfig: seeded draws within documented ranges, overrides, typed errors."""

import pytest

from dele_wbc.errors import ConfigError
from dele_wbc.tasks.ice.config import RANGES, IceConfig


def test_seeded_draws_are_deterministic_and_in_range():
    a, b = IceConfig.sample(3), IceConfig.sample(3)
    assert a == b
    assert a != IceConfig.sample(4)
    for seed in range(20):
        c = IceConfig.sample(seed)
        for name, r in RANGES.items():
            assert r.contains(getattr(c, name)), (seed, name)


def test_an_override_leaves_the_other_draws_alone():
    a = IceConfig.sample(7)
    b = IceConfig.sample(7, cube_size=0.022)
    assert b.cube_size == 0.022
    others = [n for n in RANGES if n != "cube_size"]
    assert {n: getattr(a, n) for n in others} == {n: getattr(b, n) for n in others}


def test_every_field_has_a_range_and_a_unit():
    assert set(RANGES) == set(IceConfig.__dataclass_fields__)
    assert all(r.unit for r in RANGES.values())
    assert str(RANGES["cube_size"]) == "[0.022, 0.028] m"  # the 20-30 mm, inside it


def test_bad_overrides_name_the_field_and_its_range():
    with pytest.raises(ConfigError, match=r"IceConfig.cube_friction = 0.5 is outside its range \[0.05, 0.15\]"):
        IceConfig.sample(0, cube_friction=0.5)
    with pytest.raises(ConfigError, match="unknown IceConfig field 'cube_count'"):
        IceConfig.sample(0, cube_count=30)
    with pytest.raises(ConfigError, match="cup_rgb"):
        IceConfig(cup_rgb=(2.0, 0.0, 0.0))
    with pytest.raises(ConfigError, match="is not a number"):
        IceConfig(lid_mass="heavy")
