"""``AsyncExecution``: the request point and the latency, checked against the chunks."""

from __future__ import annotations

import pytest
from config_helpers import TYPICAL_BAD, assert_named

from dele_wbc.errors import ConfigError
from dele_wbc.realtime import AsyncExecution, LatencyModel

RATE = 30.0


def test_the_default_is_the_synchronous_cadence():
    execution = AsyncExecution()
    assert execution.latency == LatencyModel() and execution.request_steps is None and execution.share_prefix
    execution.check(n_exec=15, horizon=60, action_rate=RATE)


@pytest.mark.parametrize("name", ["latency", "request_steps", "share_prefix"])
def test_every_field_is_checked_and_named(name):
    def build(value):
        AsyncExecution(**{name: value})

    for value in TYPICAL_BAD:
        if name == "request_steps" and (value is None or (type(value) is int and value >= 0)):
            continue
        if name == "share_prefix" and type(value) is bool:
            continue
        assert assert_named(build, "AsyncExecution", name, value), value


def test_a_request_at_or_before_the_window_start_is_refused():
    with pytest.raises(ConfigError, match=r"^AsyncExecution\.request_steps = 15 must be below n_exec = 15$"):
        AsyncExecution(request_steps=15).check(15, 60, RATE)
    AsyncExecution(request_steps=14).check(15, 60, RATE)


def test_a_delay_longer_than_the_window_is_refused():
    with pytest.raises(ConfigError, match=r"^AsyncExecution\.latency = .* up to 16 action steps .* n_exec = 15$"):
        AsyncExecution(LatencyModel(fixed_ms=500.0, jitter_ms=20.0)).check(15, 60, RATE)
    AsyncExecution(LatencyModel(fixed_ms=500.0)).check(15, 60, RATE)


def test_a_delay_that_runs_past_the_chunk_is_refused():
    # n_exec - r + 2 d = 15 - 0 + 2 * 9 = 33 > 30
    with pytest.raises(ConfigError, match=r"needs chunks of 33 steps .* more than horizon = 30$"):
        AsyncExecution(LatencyModel(fixed_ms=300.0), request_steps=0).check(15, 30, RATE)
    AsyncExecution(LatencyModel(fixed_ms=300.0)).check(15, 30, RATE)  # r = d: 15 + 9 = 24


def test_a_measured_latency_is_bounded_at_run_time():
    AsyncExecution(LatencyModel(fixed_ms=10_000.0, measured=True)).check(15, 60, RATE)
