"""dele_wbc.tasks.params: the shared field checks of task and part configs."""

import pytest


def test_check_non_negative_names_the_field_and_stores_floats():
    from dataclasses import dataclass

    from dele_wbc.errors import ConfigError
    from dele_wbc.tasks.params import check_non_negative

    @dataclass(frozen=True)
    class Part:
        width: float = 1
        force: float = 2.5

        def __post_init__(self) -> None:
            check_non_negative(self)

    assert Part().width == 1.0 and isinstance(Part().width, float)
    for bad in (-1.0, float("nan"), float("inf"), True, "3"):
        with pytest.raises(ConfigError, match=r"Part\.force = .* must be a finite number >= 0"):
            Part(force=bad)
