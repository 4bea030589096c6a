"""The generic stage monitor over scripted states: order, holds, unsafe, budget."""

from __future__ import annotations

import pytest
from config_helpers import ANY_VALUES, NOTHING_VALID, TYPICAL_BAD, anything, assert_named
from hypothesis import given
from hypothesis import strategies as st

from dele_wbc.errors import ConfigError
from dele_wbc.tasks.stages import MonitorError, MonitorStatus, Stage, StageMonitor

DT = 0.002


def monitor(budget_s=10.0, unsafe=None, force=None, hold=(0.0, 0.5, 0.0)):
    """Three stages over a dict state: 'a', then 'b' held for hold[1] s, then 'c'."""
    stages = [Stage(name, lambda s, n=name: bool(s.get(n)), hold_s=h) for name, h in zip("abc", hold, strict=True)]
    return StageMonitor(stages, budget_s, unsafe=unsafe, force=force)


def run(m, t0, seconds, state):
    """Feed ``state`` every DT from t0 (exclusive) for ``seconds``; return (t, status)."""
    n = round(seconds / DT)
    status = m.status
    for i in range(1, n + 1):
        status = m.update(t0 + i * DT, state)
    return t0 + n * DT, status


def test_fresh_status():
    m = monitor()
    s = m.status
    assert isinstance(s, MonitorStatus)
    assert (s.stage, s.progress, s.stage_name, s.stage_times) == (0, 0.0, "none", (None, None, None))
    assert m.stage_names == ("a", "b", "c") and m.num_stages == 3
    assert not (s.success or s.unsafe or s.terminated or s.truncated)


def test_stages_in_order_only():
    m = monitor()
    # b and c true long before a: nothing counts
    t, s = run(m, 0.0, 1.0, {"b": 1, "c": 1})
    assert s.stage == 0
    # a now, with b and c still true: a at once, b after its hold from a's instant, c with b
    t, s = run(m, t, DT, {"a": 1, "b": 1, "c": 1})
    assert s.stage == 1 and s.stage_times[0] == pytest.approx(1.002)
    t, s = run(m, t, 0.498, {"b": 1, "c": 1})
    assert s.stage == 1  # b held 0.498 s since a was reached
    t, s = run(m, t, DT, {"b": 1, "c": 1})
    assert s.stage == 3 and s.success and s.terminated and s.progress == 1.0
    assert s.stage_times[1] == s.stage_times[2] == pytest.approx(1.502)
    assert s.completion_time == pytest.approx(1.502) and s.stage_name == "c"


def test_several_stages_in_one_update():
    m = monitor(hold=(0.0, 0.0, 0.0))
    s = m.update(0.01, {"a": 1, "b": 1, "c": 1})
    assert s.stage == 3 and s.stage_times == (0.01, 0.01, 0.01)


def test_a_skipped_stage_is_not_credited():
    m = monitor(hold=(0.0, 0.0, 0.0))
    m.update(0.002, {"a": 1})
    s = m.update(0.004, {"c": 1})  # c without b
    assert s.stage == 1
    s = m.update(0.006, {"b": 1})
    assert s.stage == 2 and s.stage_times[2] is None


def test_hold_clock_restarts_on_a_false_update():
    m = monitor()
    m.update(DT, {"a": 1})
    t, _ = run(m, DT, 0.4, {"b": 1})
    t, s = run(m, t, DT, {})  # one false update
    assert s.stage == 1
    t_first = t + DT  # the clock restarts at the next true update
    t, s = run(m, t, 0.5, {"b": 1})
    assert s.stage == 1  # 0.498 s since t_first
    t, s = run(m, t, DT, {"b": 1})
    assert s.stage == 2 and s.stage_times[1] == pytest.approx(t_first + 0.5)


def test_stage_never_decreases_and_final_status_is_kept():
    m = monitor(hold=(0.0, 0.0, 0.0))
    m.update(0.1, {"a": 1})
    assert m.update(0.2, {}).stage == 1
    final = m.update(0.3, {"b": 1, "c": 1})
    assert final.success
    assert m.update(0.4, {}) == final


def test_unsafe_ends_the_trial_and_advances_nothing():
    m = monitor(unsafe=lambda s: s.get("bad"), hold=(0.0, 0.0, 0.0))
    m.update(0.1, {"a": 1})
    s = m.update(0.2, {"b": 1, "c": 1, "bad": "robot struck the frame"})
    assert s.unsafe and s.terminated and not s.success and s.stage == 1
    assert s.unsafe_reason == "robot struck the frame"
    assert m.update(0.3, {"b": 1, "c": 1}) == s


def test_budget_truncates_and_success_at_the_budget_counts():
    m = monitor(budget_s=1.0, hold=(0.0, 0.0, 0.0))
    assert not m.update(0.998, {}).truncated
    s = m.update(1.0, {})
    assert s.truncated and not s.terminated and s.stage == 0
    m = monitor(budget_s=1.0, hold=(0.0, 0.0, 0.0))
    s = m.update(1.0, {"a": 1, "b": 1, "c": 1})
    assert s.success and not s.truncated


def test_reset_start_time_and_peak_force():
    m = monitor(force=lambda s: s.get("f", 0.0), hold=(0.0, 0.0, 0.0))
    m.reset(start_time=10.0)
    m.update(10.5, {"f": 40.0})
    s = m.update(11.0, {"a": 1, "f": 12.0})
    assert s.sim_time == pytest.approx(1.0) and s.stage_times[0] == pytest.approx(1.0)
    assert s.peak_force == 40.0
    with pytest.raises(MonitorError, match="backwards"):
        m.update(10.9, {})
    m.reset()
    assert m.status.stage == 0 and m.status.peak_force == 0.0


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: Stage("", bool), "Stage.name"),
        (lambda: Stage("x", 3), "callable"),
        (lambda: Stage("x", bool, hold_s=-1.0), "hold_s"),
        (lambda: StageMonitor([], 1.0), "StageMonitor.stages = .* 1 or more"),
        (lambda: StageMonitor([Stage("x", bool), Stage("x", bool)], 1.0), "duplicate"),
        (lambda: StageMonitor([Stage("x", bool)], 0.0), "budget_s"),
    ],
)
def test_bad_input_raises_config_error(make, field):
    with pytest.raises(ConfigError, match=field):
        make()


MONITOR_ARGS = {"stages": (Stage("a", bool),), "budget_s": 1.0, "unsafe": None, "force": None, "on_reset": None}
STAGE_FIELDS = {"name": "a", "reached": bool, "hold_s": 0.0}


def build_monitor(name):
    return lambda value: StageMonitor(**{**MONITOR_ARGS, name: value})


def build_stage(name):
    return lambda value: Stage(**{**STAGE_FIELDS, name: value})


@pytest.mark.parametrize(
    "owner, name", [("StageMonitor", n) for n in MONITOR_ARGS] + [("Stage", n) for n in STAGE_FIELDS]
)
def test_every_argument_is_checked_and_named(owner, name):
    build = build_monitor(name) if owner == "StageMonitor" else build_stage(name)
    assert assert_named(build, owner, name, NOTHING_VALID)
    for value in TYPICAL_BAD:
        assert_named(build, owner, name, value)


@ANY_VALUES
@given(owner=st.sampled_from(("StageMonitor", "Stage")), index=st.integers(0, 4), value=anything())
def test_any_value_of_any_argument_is_accepted_or_a_config_error_naming_it(owner, index, value):
    names = tuple(MONITOR_ARGS if owner == "StageMonitor" else STAGE_FIELDS)
    name = names[index % len(names)]
    build = build_monitor(name) if owner == "StageMonitor" else build_stage(name)
    assert_named(build, owner, name, value)


def test_valid_arguments_keep_their_values():
    m = StageMonitor([Stage("a", bool, hold_s=1)], budget_s=2)
    assert m.stages == (Stage("a", bool, 1.0),) and type(m.stages[0].hold_s) is float
    assert type(m.budget_s) is float and m.budget_s == 2.0
