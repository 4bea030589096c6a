"""Tests of dele_wbc.retiming.fit: the dense check slows a plan until its sampled limits hold."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from retiming_helpers import HORIZON, RATE, TOL, assert_within_limits, dense_ratios, make_limits, make_plan, smooth_path

from dele_wbc.limits import JointLimits
from dele_wbc.retiming import RetimingConfig, retime


@pytest.fixture(scope="module")
def limits() -> JointLimits:
    return make_limits()


def test_fast_plan_is_slowed_down(limits):
    plan = make_plan(smooth_path(np.random.default_rng(1), speed=1.5))
    traj = retime(plan, limits, RATE)
    assert traj.duration > 1.5 * HORIZON / RATE
    assert_within_limits(traj, limits)


def test_scaled_limits_are_respected(limits):
    plan = make_plan(smooth_path(np.random.default_rng(17), speed=0.8))
    config = RetimingConfig(velocity_scale=0.5, acceleration_scale=0.5)
    traj = retime(plan, limits, RATE, config=config)
    rv, ra = dense_ratios(traj, limits)
    assert rv <= 0.5 * TOL and ra <= 0.5 * TOL
    assert traj.duration > retime(plan, limits, RATE).duration


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 8),
    steps=st.integers(1, 30),
    speed=st.floats(0.01, 2.0),
    repeat=st.integers(1, 4),
    start=st.sampled_from([None, "random", "tiny"]),
)
def test_random_plans_respect_limits(seed, n, steps, speed, repeat, start):
    rng = np.random.default_rng(seed)
    limits = make_limits(n, seed=seed % 7)
    base = smooth_path(rng, n=n, steps=steps, speed=speed)
    q = np.repeat(base, repeat, axis=0)[: steps + 1]
    v0 = None
    if start == "random":
        v0 = rng.uniform(-1.0, 1.0, n) * limits.velocity
    elif start == "tiny":
        v0 = rng.uniform(-1e-7, 1e-7, n)
    traj = retime(make_plan(q), limits, RATE, start_velocity=v0)
    assert_within_limits(traj, limits)
    assert traj.duration >= steps / RATE - 1e-12
    np.testing.assert_allclose(traj.sample(0.0)[1], 0.0 if v0 is None else v0, atol=1e-6)
    np.testing.assert_allclose(traj.sample(0.0)[0], q[0], atol=1e-12)
    np.testing.assert_allclose(traj.sample(traj.duration)[0], q[-1], atol=1e-5)
