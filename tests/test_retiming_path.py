"""Tests of dele_wbc.retiming.path: holds spread or dwelt, the grid next to stops, path velocity as time."""

from __future__ import annotations

import numpy as np
import pytest
from retiming_helpers import HORIZON, N_JOINTS, RATE, assert_within_limits, make_limits, make_plan, smooth_path

from dele_wbc.limits import JointLimits
from dele_wbc.retiming import retime
from dele_wbc.retiming.path import path_steps, step_grid, timing_nodes


@pytest.fixture(scope="module")
def limits() -> JointLimits:
    return make_limits()


def test_repeated_waypoints_are_spread(limits):
    # Every action repeated three times (a 10 Hz policy replayed at 30 Hz).
    base = smooth_path(np.random.default_rng(7), steps=20, speed=0.5)
    q = np.repeat(base, 3, axis=0)[: HORIZON + 1]
    plan = make_plan(q)
    traj = retime(plan, limits, RATE)
    assert not traj.fallback
    assert_within_limits(traj, limits)
    assert np.all(np.diff(traj.waypoint_times) > 0)
    kept = np.r_[True, np.any(np.diff(q, axis=0) != 0, axis=1)]
    got, _ = traj.sample(traj.waypoint_times[kept])
    np.testing.assert_allclose(got, q[kept], atol=1e-6)
    assert traj.duration < 1.5 * HORIZON / RATE  # no stop-and-go at every repeat


def test_long_hold_is_a_dwell(limits):
    path = smooth_path(np.random.default_rng(8), steps=50, speed=0.3)
    q = np.vstack([path[:21], np.repeat(path[20:21], 10, axis=0), path[21:]])
    assert q.shape == (HORIZON + 1, N_JOINTS)
    traj = retime(make_plan(q), limits, RATE)
    assert_within_limits(traj, limits)
    times = traj.waypoint_times
    np.testing.assert_allclose(np.diff(times[20:31]), 1.0 / RATE)  # nominal spacing
    qs, qds = traj.sample(np.linspace(times[20], times[30], 20))
    np.testing.assert_allclose(qs, np.broadcast_to(q[20], qs.shape), atol=1e-9)
    np.testing.assert_allclose(qds, 0.0, atol=1e-9)


def test_static_plan_holds(limits):
    q = np.repeat(np.random.default_rng(9).uniform(-1, 1, (1, N_JOINTS)), HORIZON + 1, axis=0)
    traj = retime(make_plan(q), limits, RATE)
    assert traj.duration == pytest.approx(HORIZON / RATE)
    np.testing.assert_allclose(traj.waypoint_times, np.arange(HORIZON + 1) / RATE)
    qs, qds = traj.sample(np.linspace(0, traj.duration, 30))
    np.testing.assert_allclose(qs, np.broadcast_to(q[0], qs.shape))
    np.testing.assert_array_equal(qds, 0.0)

    # Moving into a static plan: brake, come back to the hold, rest there.
    v0 = 0.5 * limits.velocity
    moving = retime(make_plan(q), limits, RATE, start_velocity=v0)
    np.testing.assert_allclose(moving.sample(0.0)[1], v0, atol=1e-9)
    assert_within_limits(moving, limits)
    q_end, _ = moving.sample(moving.duration)
    np.testing.assert_allclose(q_end, q[0], atol=1e-9)
    np.testing.assert_allclose(moving.end_velocity, 0.0, atol=1e-9)


def test_path_steps_merge_holds_into_dwells_or_spread_them():
    # 0, 1, 1, 1 (a hold of 2: spread), 2, then 5, 5 x 7 (a hold of 7: a dwell), 6, 6 (end hold: a dwell).
    values = [0, 1, 1, 1, 2, 5, 5, 5, 5, 5, 5, 5, 5, 6, 6]
    q = np.asarray(values, dtype=float)[:, None]
    steps = path_steps(q, tol=1e-6, dwell_min_steps=6, rate=10.0)
    np.testing.assert_array_equal(steps.kept, [0, 1, 4, 5, 13])
    np.testing.assert_array_equal(steps.hold, [0, 2, 0, 7, 1])
    np.testing.assert_array_equal(steps.dwells, [False, False, False, True, True])
    # A spread hold keeps its steps on the path; a dwell takes them out.
    np.testing.assert_array_equal(steps.knot_step, [0, 1, 4, 5, 6])
    np.testing.assert_array_equal(steps.waypoint_step, [0, 1, 2, 3, 4, 5, 5, 5, 5, 5, 5, 5, 5, 6, 6])
    np.testing.assert_allclose(steps.waypoint_wait, [0, 0, 0, 0, 0, 0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0, 0.1])


def test_step_grid_refines_the_steps_next_to_a_stop():
    knot_step = np.array([0, 1, 2, 3, 4])
    dwells = np.array([False, False, True, False, False])
    grid, boundary = step_grid(knot_step, dwells, per_step=2, rate=10.0)
    # Steps 0 and 3 touch the start and the end, steps 1 and 2 the dwell at step 2: all four get 4.
    np.testing.assert_array_equal(boundary, [0, 4, 8, 12, 16])
    np.testing.assert_allclose(grid, np.arange(17) / 40.0)
    grid, boundary = step_grid(np.arange(7), np.zeros(7, dtype=bool), per_step=2, rate=10.0)
    np.testing.assert_array_equal(boundary, [0, 4, 6, 8, 10, 12, 16])
    np.testing.assert_allclose(grid[boundary], np.arange(7) / 10.0)


def test_timing_nodes_of_a_constant_path_velocity_with_a_dwell():
    grid = np.array([0.0, 0.1, 0.2, 0.3])
    sd = np.array([1.0, 0.5, 0.5, 0.5])
    dwell = np.array([0.0, 0.0, 0.25, 0.0])
    node_t, node_s, node_sd, seg_u, first = timing_nodes(grid, sd, dwell)
    # 1 -> 0.5 over ds = 0.1 takes 2 ds / 1.5; then 0.2 s per interval, and the 0.25 s wait at s = 0.2.
    np.testing.assert_allclose(node_t, [0.0, 0.2 / 1.5, 0.2 / 1.5 + 0.2, 0.2 / 1.5 + 0.45, 0.2 / 1.5 + 0.65])
    np.testing.assert_allclose(node_s, [0.0, 0.1, 0.2, 0.2, 0.3])
    np.testing.assert_allclose(seg_u, [(0.25 - 1.0) / 0.2, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(first, [0, 1, 2, 4])
