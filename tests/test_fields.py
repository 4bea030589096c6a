"""dele_wbc._fields: each rule's canonical values and its ConfigError naming the field."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum

import numpy as np
import pytest
from config_helpers import ANY_VALUES, anything
from hypothesis import given
from hypothesis import strategies as st

from dele_wbc._fields import (
    Choice,
    Flag,
    InstanceOf,
    Integer,
    MappingOf,
    OrNone,
    ParamRange,
    Real,
    Text,
    TupleOf,
    check_fields,
    check_non_negative,
    check_value,
    checked,
    fail,
)
from dele_wbc.errors import ConfigError

W = "Owner.field"


def test_real_stores_floats_and_keeps_an_ints_value():
    rule = Real(0.0, 2.0)
    for value, want in ((1, 1.0), (np.int64(2), 2.0), (np.float32(0.5), 0.5), (0, 0.0)):
        got = rule.coerce(W, value)
        assert type(got) is float and got == want


@pytest.mark.parametrize(
    "rule, inside, outside",
    [
        (Real(0.0, 1.0), (0.0, 1.0), (-1e-12, 1.0 + 1e-12, math.inf)),
        (Real(0.0, 1.0, open_low=True), (1e-300, 1.0), (0.0,)),
        (Real(0.0, 1.0, open_high=True), (0.0, 1.0 - 1e-16), (1.0,)),
        (Real(0.0, open_low=True), (1e300,), (0.0, math.inf)),
        (Real(0.0, math.inf, open_low=True, allow_inf=True), (math.inf, 1e-9), (0.0, -math.inf)),
        (Real(), (-1e300, 1e300), (math.inf, -math.inf)),
    ],
)
def test_real_intervals(rule, inside, outside):
    for x in inside:
        assert rule.coerce(W, x) == x
    for x in (*outside, math.nan):
        with pytest.raises(ConfigError, match=rf"Owner\.field = .* is outside its range {re_escape(str(rule))}"):
            rule.coerce(W, x)


def re_escape(text: str) -> str:
    import re

    return re.escape(text)


def test_real_range_text():
    assert str(Real(0.0, 1.0, open_low=True, unit="m")) == "(0.0, 1.0] m"
    assert str(Real(0.0)) == "[0.0, inf)"
    assert str(Real(0.0, math.inf, allow_inf=True)) == "[0.0, inf]"


@pytest.mark.parametrize("bad", [True, np.bool_(True), "1.0", None, [1.0], 1j, object()])
def test_real_refuses_what_is_not_a_number(bad):
    with pytest.raises(ConfigError, match=r"Owner\.field = .* is not a number"):
        Real().coerce(W, bad)


def test_real_huge_int_is_outside_not_an_overflow():
    with pytest.raises(ConfigError, match="outside its range"):
        Real().coerce(W, 10**400)
    assert Real(0.0, math.inf, allow_inf=True).coerce(W, 10**400) == math.inf


def test_integer():
    rule = Integer(1, 10)
    assert rule.coerce(W, np.int32(3)) == 3 and type(rule.coerce(W, np.int32(3))) is int
    for bad in (True, 2.0, "3", None):
        with pytest.raises(ConfigError, match=r"Owner\.field = .* is not an int"):
            rule.coerce(W, bad)
    for bad in (0, 11):
        with pytest.raises(ConfigError, match=re_escape(f"Owner.field = {bad} is outside its range [1, 10]")):
            rule.coerce(W, bad)
    assert str(Integer(0)) == "[0, inf)" and Integer().coerce(W, -(10**30)) == -(10**30)


def test_flag_text_instance_callable():
    assert Flag().coerce(W, np.bool_(True)) is True
    for bad in (1, 0, "True", None):
        with pytest.raises(ConfigError, match="is not a bool"):
            Flag().coerce(W, bad)
    assert Text().coerce(W, "a") == "a"
    for bad in ("", 3, None):
        with pytest.raises(ConfigError, match="is not a non-empty string"):
            Text().coerce(W, bad)
    assert InstanceOf(Callable).coerce(W, len) is len
    with pytest.raises(ConfigError, match="Owner.field = 3 is not callable"):
        InstanceOf(Callable).coerce(W, 3)
    with pytest.raises(ConfigError, match="Owner.field = 'x' is not an Enum"):
        InstanceOf(Enum).coerce(W, "x")


class Mode(str, Enum):
    A = "a"
    B = "b"


def test_choice_of_values_and_of_an_enum():
    rule = Choice(("daqp", "osqp"))
    assert rule.coerce(W, "osqp") == "osqp"
    for bad in ("quadprog", 1, None, ["daqp"], np.array(["daqp"])):
        with pytest.raises(ConfigError, match=re_escape("is not one of ('daqp', 'osqp')")):
            rule.coerce(W, bad)
    assert Choice((1, 2)).coerce(W, 2) == 2
    with pytest.raises(ConfigError):
        Choice((1, 2)).coerce(W, True)  # a bool is not the option 1
    assert Choice(Mode).coerce(W, "b") is Mode.B and Choice(Mode).coerce(W, Mode.A) is Mode.A
    for bad in ("c", {}, [1]):
        with pytest.raises(ConfigError, match=re_escape("is not one of ('a', 'b')")):
            Choice(Mode).coerce(W, bad)


def test_or_none():
    rule = OrNone(Integer(1))
    assert rule.coerce(W, None) is None and rule.coerce(W, 2) == 2
    with pytest.raises(ConfigError, match="outside its range"):
        rule.coerce(W, 0)
    assert str(rule) == "None or an int in [1, inf)"


def test_tuple_of_names_the_item_and_stores_a_tuple():
    rule = TupleOf(Integer(1), length=2)
    assert rule.coerce(W, [2, np.int64(3)]) == (2, 3)
    with pytest.raises(ConfigError, match=re_escape("Owner.field[1] = 0 is outside its range [1, inf)")):
        rule.coerce(W, (1, 0))
    for bad in ((1,), (1, 2, 3), "ab", {1: 2}, 5, np.array([1, 2])):
        with pytest.raises(ConfigError, match=re_escape("is not a tuple of 2 items, each an int in [1, inf)")):
            rule.coerce(W, bad)
    with pytest.raises(ConfigError, match="distinct"):
        TupleOf(Integer(0), distinct=True).coerce(W, (6, 6))
    with pytest.raises(ConfigError, match="1 or more"):
        TupleOf(Integer(0), min_length=1).coerce(W, ())


def test_mapping_of_names_the_key():
    rule = MappingOf(("a", "b"), Real(0.0))
    got = rule.coerce(W, {"b": 1, "a": 0.5})
    assert got == {"b": 1.0, "a": 0.5} and list(got) == ["b", "a"] and type(got["b"]) is float
    with pytest.raises(ConfigError, match=re_escape("Owner.field = {'c': 1.0} has keys ['c']")):
        rule.coerce(W, {"c": 1.0})
    with pytest.raises(ConfigError, match=re_escape("Owner.field['a'] = -1 is outside its range")):
        rule.coerce(W, {"a": -1})
    with pytest.raises(ConfigError, match="is not a mapping"):
        rule.coerce(W, [("a", 1.0)])


def test_param_range_as_the_task_configs_read_it():
    r = ParamRange(1.0, 2.0, "kg", also=(0.0,))
    assert r.coerce(W, 1) == 1.0 and r.coerce(W, 0) == 0.0
    assert str(r) == "[1.0, 2.0] or 0.0 kg"
    with pytest.raises(ConfigError, match=re_escape("Owner.field = 3.0 is outside its range [1.0, 2.0] or 0.0 kg")):
        r.coerce(W, 3)
    for bad in (True, "heavy", None, 10**400):
        with pytest.raises(ConfigError, match="is not a number"):
            r.coerce(W, bad)
    colour = ParamRange((0.0, 0.0), (1.0, 1.0), "rgb")
    assert colour.coerce(W, [0.5, 1]) == (0.5, 1.0)
    with pytest.raises(ConfigError, match="is not 2 numbers"):
        colour.coerce(W, 0.5)
    with pytest.raises(ConfigError, match="outside its range"):
        colour.coerce(W, (0.5, 0.5, 0.5))
    assert r.sample(np.random.default_rng(0)) == np.random.default_rng(0).uniform(1.0, 2.0)


class Strict(ConfigError):
    """A ConfigError subclass a package raises for its own configs."""


@dataclass(frozen=True)
class Part:
    width: float = checked(Real(0.0), 1)
    count: int = checked(Integer(1), 2)
    label: str = "free"  # no rule: left as given

    def __post_init__(self) -> None:
        check_fields(self)


def test_check_fields_stores_canonical_values_in_declaration_order():
    part = Part(width=np.int64(3))
    assert part.width == 3.0 and type(part.width) is float and part.count == 2
    assert Part().width == 1.0 and type(Part().width) is float
    assert Part(label=None).label is None
    with pytest.raises(ConfigError, match=r"^Part\.width = -1 is outside its range \[0\.0, inf\)$"):
        Part(width=-1, count=0)  # the first bad field in declaration order


def test_check_value_raises_the_asked_subclass_with_the_same_message():
    with pytest.raises(Strict, match=r"^Owner\.field = 0 is outside its range \[1, inf\)$"):
        check_value(W, 0, Integer(1), Strict)
    assert isinstance(fail(W, 1, "is odd", Strict), Strict) and str(fail(W, 1, "is odd")) == "Owner.field = 1 is odd"


def test_check_non_negative_names_the_field_and_stores_floats():
    @dataclass(frozen=True)
    class Threshold:
        width: float = 1
        force: float = 2.5

        def __post_init__(self) -> None:
            check_non_negative(self)

    assert Threshold().width == 1.0 and isinstance(Threshold().width, float)
    for bad in (-1.0, math.nan, math.inf, True, "3"):
        with pytest.raises(
            ConfigError, match=r"^Threshold\.force = .* (is outside its range \[0\.0, inf\)|is not a number)"
        ):
            Threshold(force=bad)


RULES = [
    Real(0.0, 1.0, open_low=True),
    Real(0.0, math.inf, allow_inf=True),
    Integer(1, 5),
    Flag(),
    Choice(("a", "b")),
    Choice(Mode),
    Text(),
    InstanceOf(Callable),
    OrNone(Real()),
    TupleOf(Integer(0), length=2, distinct=True),
    MappingOf(("a",), Real()),
    ParamRange(0.0, 1.0, "m"),
    ParamRange((0.0, 0.0), (1.0, 1.0), "rgb"),
]


@ANY_VALUES
@given(rule=st.sampled_from(RULES), value=anything())
def test_any_value_is_accepted_or_a_config_error_naming_the_field(rule, value):
    try:
        rule.coerce(W, value)
    except ConfigError as exc:
        assert str(exc).startswith("Owner.field"), str(exc)


@ANY_VALUES
@given(value=st.one_of(st.integers(), st.floats(allow_nan=True, allow_infinity=True)))
def test_a_real_accepted_is_a_float_inside_its_interval(value):
    rule = Real(-1.0, 1.0, open_high=True)
    try:
        x = rule.coerce(W, value)
    except ConfigError:
        assert not (-1.0 <= value < 1.0)
    else:
        assert type(x) is float and -1.0 <= x < 1.0 and x == value
