"""Tests of dele_wbc.retiming.retimer: limits, nominal timing, chunk joins, start-velocity clipping, input errors."""

from __future__ import annotations

import numpy as np
import pytest
from retiming_helpers import (
    HORIZON,
    N_JOINTS,
    RATE,
    TOL,
    assert_within_limits,
    continuation,
    make_limits,
    make_plan,
    smooth_path,
)

from dele_wbc.errors import RetimingError
from dele_wbc.limits import JointLimits
from dele_wbc.retiming import retime


@pytest.fixture(scope="module")
def limits() -> JointLimits:
    return make_limits()


@pytest.mark.parametrize("speed", [0.1, 0.3, 0.8])
def test_limits_respected_and_never_faster_than_nominal(limits, speed):
    rng = np.random.default_rng(int(speed * 100))
    for _ in range(4):
        plan = make_plan(smooth_path(rng, speed=speed))
        traj = retime(plan, limits, RATE)
        assert not traj.fallback
        assert_within_limits(traj, limits)
        assert traj.duration >= HORIZON / RATE
        # Waypoint k is reached no earlier than its nominal time k / rate.
        assert np.all(traj.waypoint_times >= np.arange(HORIZON + 1) / RATE - 1e-9)
        assert np.all(np.diff(traj.waypoint_times) > 0)


def test_slow_plan_keeps_the_policy_timing(limits):
    # Well inside the limits, the path velocity stays at the nominal one: waypoints
    # are one action period apart, apart from the start from rest and the stop.
    plan = make_plan(smooth_path(np.random.default_rng(2), speed=0.02))
    traj = retime(plan, limits, RATE)
    np.testing.assert_allclose(np.diff(traj.waypoint_times[10:50]), 1.0 / RATE, atol=1e-6)
    assert traj.duration < 1.1 * HORIZON / RATE


@pytest.mark.parametrize("speed", [0.1, 0.3, 0.8])
def test_chunks_join_with_continuous_velocity(limits, speed):
    rng = np.random.default_rng(10 + int(10 * speed))
    for _ in range(3):
        cut, q_end, qd_end, nxt = continuation(rng, limits, speed)
        np.testing.assert_allclose(qd_end, cut.end_velocity, atol=1e-12)
        assert np.max(np.abs(cut.end_velocity)) > 1e-3  # the cut ends while moving
        second = retime(make_plan(nxt), limits, RATE, start_velocity=cut.end_velocity)
        q0, qd0 = second.sample(0.0)
        np.testing.assert_allclose(q0, q_end, atol=1e-9)
        np.testing.assert_allclose(qd0, qd_end, atol=1e-6)
        assert_within_limits(second, limits)
        assert second.duration >= HORIZON / RATE
        # Past the start blend (usually none) the waypoints are exact.
        after = second.waypoint_times >= second.blend_duration
        q, _ = second.sample(second.waypoint_times[after])
        np.testing.assert_allclose(q, nxt[after], atol=1e-6)


def test_start_velocity_beyond_limits_is_clipped(limits):
    plan = make_plan(smooth_path(np.random.default_rng(4)))
    v0 = 3.0 * limits.velocity * np.sign(np.random.default_rng(5).standard_normal(N_JOINTS))
    traj = retime(plan, limits, RATE, start_velocity=v0)
    assert traj.start_velocity_clipped
    _, qd0 = traj.sample(0.0)
    np.testing.assert_allclose(qd0, np.clip(v0, -TOL * limits.velocity, TOL * limits.velocity))
    assert_within_limits(traj, limits)


def test_limits_are_matched_by_name(limits):
    plan = make_plan(smooth_path(np.random.default_rng(14)))
    order = np.random.default_rng(15).permutation(N_JOINTS)
    shuffled = limits.subset([limits.names[i] for i in order])
    a = retime(plan, limits, RATE)
    b = retime(plan, shuffled, RATE)
    np.testing.assert_allclose(a.waypoint_times, b.waypoint_times)
    # A superset of joints is fine too.
    extra = JointLimits(
        names=limits.names + ("astribot_head_joint_1",),
        lower=np.r_[limits.lower, -1.0],
        upper=np.r_[limits.upper, 1.0],
        velocity=np.r_[limits.velocity, 1.0],
        acceleration=np.r_[limits.acceleration, 1.0],
    )
    np.testing.assert_allclose(retime(plan, extra, RATE).waypoint_times, a.waypoint_times)


def test_malformed_input_raises(limits):
    rng = np.random.default_rng(16)
    q = smooth_path(rng)
    plan = make_plan(q)
    with pytest.raises(RetimingError):
        retime(plan, {"velocity": limits.velocity}, RATE)
    wrong_names = make_plan(q, names=tuple(f"other_{i}" for i in range(N_JOINTS)))
    with pytest.raises(RetimingError):
        retime(wrong_names, limits, RATE)
    with pytest.raises(RetimingError):
        retime(make_plan(q[:, :-1], names=limits.names), limits, RATE)  # q narrower than names
    bad = q.copy()
    bad[5, 3] = np.nan
    with pytest.raises(RetimingError):
        retime(make_plan(bad), limits, RATE)
    with pytest.raises(RetimingError):
        retime(make_plan(q, gripper=np.zeros((HORIZON - 1, 2))), limits, RATE)
    with pytest.raises(RetimingError):
        retime(make_plan(q[:1]), limits, RATE)  # no step at all
    for rate in (0.0, -30.0, np.nan, np.inf):
        with pytest.raises(RetimingError):
            retime(plan, limits, rate)
    for v0 in (np.zeros(N_JOINTS - 1), np.full(N_JOINTS, np.nan), np.full(N_JOINTS, np.inf)):
        with pytest.raises(RetimingError):
            retime(plan, limits, RATE, start_velocity=v0)
    with pytest.raises(RetimingError):
        retime(plan, limits, RATE, initial_gripper=np.zeros(3))
    with pytest.raises(RetimingError):
        retime(plan, limits, RATE).sample(np.nan)
