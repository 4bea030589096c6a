"""dele_wbc.tasks.params: task configs' sampled fields, on the checks every config shares."""

import pytest


def test_the_checks_are_the_shared_ones():
    from dele_wbc import _fields
    from dele_wbc.tasks import params

    for name in ("ParamRange", "check_fields", "check_non_negative"):
        assert getattr(params, name) is getattr(_fields, name)


def test_param_fields_are_checked_ranged_and_sampled():
    from dataclasses import dataclass

    from dele_wbc.errors import ConfigError
    from dele_wbc.tasks.params import ParamRange, check_fields, param, ranges_of, sample_config

    @dataclass(frozen=True)
    class Part:
        width: float = param(1.5, 1.0, 2.0, "m")
        colour: tuple = param((0.5, 0.5), (0.0, 0.0), (1.0, 1.0), "rgb")
        label: str = "free"

        def __post_init__(self) -> None:
            check_fields(self)

    assert dict(ranges_of(Part)) == {
        "width": ParamRange(1.0, 2.0, "m"),
        "colour": ParamRange((0.0, 0.0), (1.0, 1.0), "rgb"),
    }
    assert Part(width=2).width == 2.0 and isinstance(Part(width=2).width, float)
    drawn = sample_config(Part, 0, colour=[1, 0])
    assert 1.0 <= drawn.width <= 2.0 and drawn.colour == (1.0, 0.0) and drawn.label == "free"
    assert sample_config(Part, 0).width == drawn.width  # an override leaves the other draws alone
    with pytest.raises(ConfigError, match=r"^Part\.width = 3\.0 is outside its range \[1\.0, 2\.0\] m$"):
        sample_config(Part, 0, width=3)
    with pytest.raises(ConfigError, match="unknown Part field 'height'"):
        sample_config(Part, 0, height=1.0)
