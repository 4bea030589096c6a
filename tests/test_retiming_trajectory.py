"""Tests of dele_wbc.retiming.trajectory: sampling, the end at rest, the cut, gripper events, servo samples."""

from __future__ import annotations

import numpy as np
import pytest
from retiming_helpers import HORIZON, N_JOINTS, RATE, make_limits, make_plan, smooth_path

from dele_wbc.errors import RetimingError
from dele_wbc.limits import JointLimits
from dele_wbc.retiming import retime


@pytest.fixture(scope="module")
def limits() -> JointLimits:
    return make_limits()


def test_waypoints_are_passed_through(limits):
    plan = make_plan(smooth_path(np.random.default_rng(3), speed=0.5))
    traj = retime(plan, limits, RATE)
    q, _ = traj.sample(traj.waypoint_times)
    np.testing.assert_allclose(q, plan.q, atol=1e-6)
    assert traj.blend_duration == 0.0
    # Ends on the last waypoint, at rest, and holds it.
    q_end, qd_end = traj.sample(traj.duration + 1.0)
    np.testing.assert_allclose(q_end, plan.q[-1], atol=1e-9)
    np.testing.assert_array_equal(qd_end, 0.0)
    np.testing.assert_allclose(traj.end_velocity, 0.0, atol=1e-9)


def test_cut(limits):
    plan = make_plan(smooth_path(np.random.default_rng(6), speed=0.5))
    traj = retime(plan, limits, RATE)
    cut = traj.cut(30)
    assert cut.duration == pytest.approx(traj.waypoint_times[30])
    assert cut.horizon == 30 and cut.gripper.shape == (30, 2)
    np.testing.assert_array_equal(cut.waypoint_times, traj.waypoint_times[:31])
    t = np.linspace(0, cut.duration, 50)
    np.testing.assert_allclose(cut.sample(t)[1], traj.sample(t)[1])
    q_after, qd_after = cut.sample(cut.duration + 0.1)
    np.testing.assert_allclose(q_after, plan.q[30], atol=1e-6)
    np.testing.assert_array_equal(qd_after, 0.0)
    for bad in (0, 61, 2.5):
        with pytest.raises(RetimingError):
            traj.cut(bad)


def test_gripper_events(limits):
    q = smooth_path(np.random.default_rng(18))
    gripper = np.zeros((HORIZON, 2))
    gripper[10:, 0] = 1  # close left with step 10, i.e. on reaching waypoint 11
    gripper[40:, 1] = 1
    traj = retime(make_plan(q, gripper=gripper), limits, RATE)
    t_left, t_right = traj.waypoint_times[11], traj.waypoint_times[41]
    np.testing.assert_array_equal(traj.gripper_times, traj.waypoint_times[1:])
    np.testing.assert_array_equal(traj.gripper_at(0.0), [0, 0])
    np.testing.assert_array_equal(traj.gripper_at(t_left - 1e-6), [0, 0])
    np.testing.assert_array_equal(traj.gripper_at(t_left), [1, 0])
    np.testing.assert_array_equal(traj.gripper_at(t_right), [1, 1])
    np.testing.assert_array_equal(traj.gripper_at(traj.duration + 5), [1, 1])
    assert traj.gripper_at(np.array([0.0, t_left, t_right])).shape == (3, 2)
    # Before waypoint 1's time the given initial state holds.
    start_closed = retime(make_plan(q, gripper=gripper), limits, RATE, initial_gripper=[1, 1])
    np.testing.assert_array_equal(start_closed.gripper_at(0.0), [1, 1])
    np.testing.assert_array_equal(start_closed.gripper_at(start_closed.waypoint_times[1]), [0, 0])


def test_sample_shapes_and_servo_samples(limits):
    traj = retime(make_plan(smooth_path(np.random.default_rng(19))), limits, RATE)
    q, qd = traj.sample(0.3)
    assert q.shape == (N_JOINTS,) and qd.shape == (N_JOINTS,)
    q, qd = traj.sample(np.linspace(0, 1, 7))
    assert q.shape == (7, N_JOINTS) and qd.shape == (7, N_JOINTS)
    assert traj.sample_qdd(np.zeros((2, 3))).shape == (2, 3, N_JOINTS)
    np.testing.assert_allclose(traj.sample(-1.0)[0], traj.sample(0.0)[0])
    t, qs, qds = traj.servo_samples()
    np.testing.assert_allclose(np.diff(t), 1.0 / 500.0)
    assert t[0] == 0.0 and traj.duration - 1.0 / 500.0 < t[-1] <= traj.duration
    assert qs.shape == qds.shape == (len(t), N_JOINTS)
    assert len(traj.servo_samples(100.0)[0]) == int(np.floor(traj.duration * 100.0 + 1e-9)) + 1
