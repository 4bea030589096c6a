"""``LatencyModel``: the delay of each chunk in action steps, fixed, seeded or measured."""

from __future__ import annotations

import math

import numpy as np
import pytest
from config_helpers import TYPICAL_BAD, assert_named

from dele_wbc.errors import ConfigError
from dele_wbc.realtime import LatencyModel, delay_steps

RATE = 30.0


@pytest.mark.parametrize(("ms", "steps"), [(0.0, 0), (1.0, 1), (100.0, 3), (101.0, 4), (200.0, 6), (300.0, 9)])
def test_a_delay_is_the_latency_rounded_up_to_action_steps(ms, steps):
    assert delay_steps(ms, RATE) == steps


def test_a_fixed_latency_gives_the_same_delay_every_chunk():
    stream = LatencyModel(fixed_ms=200.0).stream(seed=5, action_rate=RATE)
    assert [stream.next_steps() for _ in range(5)] == [6] * 5
    assert LatencyModel(fixed_ms=200.0).mode == "fixed"


def test_a_seeded_latency_is_a_function_of_the_seed_alone():
    model = LatencyModel(fixed_ms=100.0, jitter_ms=200.0)
    draws = [model.stream(7, RATE).next_ms() for _ in range(2)]
    a = model.stream(7, RATE)
    b = model.stream(7, RATE)
    c = model.stream(8, RATE)
    seq_a = [a.next_ms() for _ in range(20)]
    assert seq_a == [b.next_ms() for _ in range(20)]
    assert seq_a != [c.next_ms() for _ in range(20)]
    assert draws[0] == draws[1] == seq_a[0]
    assert all(100.0 <= x < 300.0 for x in seq_a)
    assert model.mode == "seeded" and model.deterministic
    assert model.max_steps(RATE) == 9


def test_the_measured_latency_adds_the_previous_requests_wall_time():
    stream = LatencyModel(fixed_ms=20.0, measured=True).stream(0, RATE)
    assert stream.next_ms(0.0) == 20.0
    assert stream.next_ms(80.0) == 100.0 and stream.next_steps(80.0) == 3
    assert stream.next_ms(-5.0) == 20.0  # a negative time counts as none
    model = LatencyModel(measured=True)
    assert model.mode == "measured" and not model.deterministic and model.max_steps(RATE) is None


@pytest.mark.parametrize("name", ["fixed_ms", "jitter_ms", "measured"])
def test_every_field_is_checked_and_named(name):
    def build(value):
        LatencyModel(**{name: value})

    for value in TYPICAL_BAD:
        if name == "measured" and isinstance(value, (bool, np.bool_)):
            continue
        if name != "measured" and value in (0,) and not isinstance(value, bool):
            continue
        assert assert_named(build, "LatencyModel", name, value), value


def test_a_negative_or_nan_latency_is_refused_by_name():
    with pytest.raises(ConfigError, match=r"^LatencyModel\.fixed_ms = -1\.0 is outside its range"):
        LatencyModel(fixed_ms=-1.0)
    with pytest.raises(ConfigError, match=r"^LatencyModel\.jitter_ms = nan"):
        LatencyModel(jitter_ms=math.nan)


def test_jitter_and_measured_are_one_random_part_too_many():
    with pytest.raises(ConfigError, match=r"^LatencyModel\.jitter_ms = 5\.0 must be 0 with measured"):
        LatencyModel(jitter_ms=5.0, measured=True)
