"""Tests of dele_wbc.retiming: limits, waypoints, chunk joins, holds, failures, input errors."""

from __future__ import annotations

import numpy as np
import pytest
import toppra.algorithm
import toppra.constraint
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicSpline

from dele_wbc import retiming
from dele_wbc.errors import ConfigError, RetimingError
from dele_wbc.limits import JointLimits
from dele_wbc.plan import Plan
from dele_wbc.retiming import RetimingConfig, Trajectory, retime

N_JOINTS = 23
HORIZON = 60
RATE = 30.0
TOL = 1.01  # the dense check's 1 % overshoot tolerance
DENSE_RATE = 2000.0  # 4x the retimer's own check rate


def make_limits(n: int = N_JOINTS, seed: int = 0) -> JointLimits:
    rng = np.random.default_rng(seed)
    velocity = rng.uniform(1.0, 8.0, n)
    acceleration = rng.uniform(5.0, 20.0, n)
    # A few tight joints (torso-like), which bind first.
    tight = min(n, 3)
    velocity[:tight] = [0.5, 0.6, 0.8][:tight]
    acceleration[:tight] = [2.0, 3.0, 4.0][:tight]
    return JointLimits(
        names=tuple(f"joint_{i}" for i in range(n)),
        lower=np.full(n, -np.inf),
        upper=np.full(n, np.inf),
        velocity=velocity[:n],
        acceleration=acceleration[:n],
    )


def smooth_path(rng, n=N_JOINTS, steps=HORIZON, speed=0.3, start=None) -> np.ndarray:
    """(steps + 1, n) waypoints of a random smooth motion (sums of sinusoids)."""
    t = np.arange(steps + 1)[:, None] / RATE
    q = np.zeros((steps + 1, n))
    for _ in range(3):
        omega = rng.uniform(0.5, 3.0, n) * np.pi
        amplitude = rng.uniform(0.0, 0.3, n) * speed
        q += amplitude * np.sin(omega * t + rng.uniform(0, 2 * np.pi, n))
    q -= q[0]
    return q + (rng.uniform(-1, 1, n) if start is None else start)


def make_plan(q: np.ndarray, gripper: np.ndarray | None = None, names=None) -> Plan:
    horizon = q.shape[0] - 1
    names = tuple(f"joint_{i}" for i in range(q.shape[1])) if names is None else names
    return Plan(
        joint_names=names,
        q=q,
        gripper=np.zeros((horizon, 2)) if gripper is None else gripper,
        position_error=np.zeros((horizon, 2)),
        rotation_error=np.zeros((horizon, 2)),
        reached=np.ones(horizon, dtype=bool),
        joint_limited=np.zeros(horizon, dtype=bool),
        collision_limited=np.zeros(horizon, dtype=bool),
        infeasible=np.zeros(horizon, dtype=bool),
    )


def dense_ratios(traj: Trajectory, limits: JointLimits) -> tuple[float, float]:
    """Worst |qd| / v and |qdd| / a over a grid 4x denser than the retimer's check."""
    t = np.linspace(0.0, traj.duration, int(traj.duration * DENSE_RATE) + 2)
    _, qd = traj.sample(t)
    qdd = traj.sample_qdd(t)
    return (
        float(np.max(np.abs(qd) / limits.velocity)),
        float(np.max(np.abs(qdd) / limits.acceleration)),
    )


def assert_within_limits(traj: Trajectory, limits: JointLimits) -> None:
    rv, ra = dense_ratios(traj, limits)
    assert rv <= TOL, f"velocity {rv:.4f} x limit"
    assert ra <= TOL, f"acceleration {ra:.4f} x limit"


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


def test_fast_plan_is_slowed_down(limits):
    plan = make_plan(smooth_path(np.random.default_rng(1), speed=1.5))
    traj = retime(plan, limits, RATE)
    assert traj.duration > 1.5 * HORIZON / RATE
    assert_within_limits(traj, limits)


def test_slow_plan_keeps_the_policy_timing(limits):
    # Well inside the limits, the path velocity stays at the nominal one: waypoints
    # are one action period apart, apart from the start from rest and the stop.
    plan = make_plan(smooth_path(np.random.default_rng(2), speed=0.02))
    traj = retime(plan, limits, RATE)
    np.testing.assert_allclose(np.diff(traj.waypoint_times[10:50]), 1.0 / RATE, atol=1e-6)
    assert traj.duration < 1.1 * HORIZON / RATE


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


def _continuation(rng, limits, speed):
    """A chunk, its cut at 30, and the next chunk from the cut's end along the same motion."""
    motion = smooth_path(rng, steps=2 * HORIZON, speed=speed)
    first = retime(make_plan(motion[: HORIZON + 1]), limits, RATE)
    cut = first.cut(30)
    q_end, qd_end = cut.sample(cut.duration)
    nxt = motion[30 : 30 + HORIZON + 1].copy()
    nxt[0] = q_end
    return cut, q_end, qd_end, nxt


@pytest.mark.parametrize("speed", [0.1, 0.3, 0.8])
def test_chunks_join_with_continuous_velocity(limits, speed):
    rng = np.random.default_rng(10 + int(10 * speed))
    for _ in range(3):
        cut, q_end, qd_end, nxt = _continuation(rng, limits, speed)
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


def test_join_with_an_unrelated_next_plan(limits):
    # The next chunk goes elsewhere: the start velocity is still met exactly, and
    # the blend that turns the motion around keeps the limits.
    rng = np.random.default_rng(20)
    for _ in range(3):
        cut, q_end, qd_end, _ = _continuation(rng, limits, 0.5)
        other = smooth_path(rng, speed=0.5, start=q_end)
        second = retime(make_plan(other), limits, RATE, start_velocity=qd_end)
        q0, qd0 = second.sample(0.0)
        np.testing.assert_allclose(q0, q_end, atol=1e-9)
        np.testing.assert_allclose(qd0, qd_end, atol=1e-6)
        assert_within_limits(second, limits)
        assert not second.fallback


def test_start_velocity_beyond_limits_is_clipped(limits):
    plan = make_plan(smooth_path(np.random.default_rng(4)))
    v0 = 3.0 * limits.velocity * np.sign(np.random.default_rng(5).standard_normal(N_JOINTS))
    traj = retime(plan, limits, RATE, start_velocity=v0)
    assert traj.start_velocity_clipped
    _, qd0 = traj.sample(0.0)
    np.testing.assert_allclose(qd0, np.clip(v0, -TOL * limits.velocity, TOL * limits.velocity))
    assert_within_limits(traj, limits)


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


def _check_fallback(limits, rng):
    plan = make_plan(smooth_path(rng, speed=0.5))
    traj = retime(plan, limits, RATE)
    assert traj.fallback
    assert_within_limits(traj, limits)
    assert traj.duration >= HORIZON / RATE
    q, _ = traj.sample(traj.waypoint_times)
    np.testing.assert_allclose(q, plan.q, atol=1e-6)
    v0 = 0.5 * limits.velocity
    moving = retime(plan, limits, RATE, start_velocity=v0)
    assert moving.fallback
    np.testing.assert_allclose(moving.sample(0.0)[1], v0, atol=1e-9)
    assert_within_limits(moving, limits)


def test_uncontrollable_path_falls_back(limits, monkeypatch):
    # TOPP-RA finds no controllable set (its "None" result)
    monkeypatch.setattr(retiming, "_controllable_sets", lambda solver: None)
    _check_fallback(limits, np.random.default_rng(11))


def test_toppra_raising_falls_back(limits, monkeypatch):
    def boom(*args):
        raise RuntimeError("solver exploded")

    monkeypatch.setattr(retiming, "_forward_pass", boom)
    _check_fallback(limits, np.random.default_rng(12))


def test_toppra_nan_falls_back(limits, monkeypatch):
    original = retiming._forward_pass

    def nan_result(*args):
        return np.full_like(original(*args), np.nan)

    monkeypatch.setattr(retiming, "_forward_pass", nan_result)
    _check_fallback(limits, np.random.default_rng(13))


def test_collapsed_toppra_result_is_replaced(limits, monkeypatch):
    # A path velocity that TOPP-RA let collapse (here: forced to 1e-3) would take
    # minutes; the faster fallback is used instead.
    original = retiming._forward_pass

    def collapsed(*args):
        xs = original(*args)
        xs[1:-1] = np.minimum(xs[1:-1], 1e-6)
        return xs

    monkeypatch.setattr(retiming, "_forward_pass", collapsed)
    plan = make_plan(smooth_path(np.random.default_rng(21), speed=0.3))
    traj = retime(plan, limits, RATE)
    assert traj.fallback
    assert traj.duration < 20 * HORIZON / RATE
    assert_within_limits(traj, limits)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("sd_start", [0.0, 0.3, 2.0])
def test_passes_equal_toppra(limits, seed, sd_start):
    """The backward and forward passes give toppra.algorithm.TOPPRA's path velocities."""
    q = smooth_path(np.random.default_rng(30 + seed), speed=0.6)
    path = retiming._SplinePath(CubicSpline(np.arange(HORIZON + 1) / RATE, q, bc_type="natural"))
    grid = np.linspace(0.0, HORIZON / RATE, 2 * HORIZON + 1)
    x_max = np.ones(len(grid))
    x_max[-1] = 0.0
    constraints = [
        toppra.constraint.JointVelocityConstraint(limits.velocity),
        toppra.constraint.JointAccelerationConstraint(limits.acceleration),
    ]
    ours = retiming._toppra_profile(path, grid, x_max, sd_start, constraints, retry_start=False)
    algo = toppra.algorithm.TOPPRA(
        [*constraints, retiming._PathVelocityCap(x_max)], path, gridpoints=grid, solver_wrapper="seidel"
    )
    _, sd_ref, _ = algo.compute_parameterization(sd_start, 0.0)
    if sd_start > 1.0:  # above the cap: not controllable, for both
        assert ours is None and sd_ref is None
        return
    assert ours is not None and sd_ref is not None
    assert np.all(ours[1:-1] > 0)  # it moved: a real profile, not the cap alone
    np.testing.assert_array_equal(ours, np.clip(sd_ref, 0.0, 1.0))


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


@pytest.mark.parametrize(
    "kwargs",
    [
        {"gridpoints_per_step": 0},
        {"velocity_scale": 0.0},
        {"acceleration_scale": 1.5},
        {"grid_margin": -0.1},
        {"check_rate": 0.0},
        {"overshoot_tolerance": 0.9},
        {"dwell_min_steps": 0},
    ],
)
def test_config_is_validated(kwargs):
    with pytest.raises(ConfigError):
        RetimingConfig(**kwargs)


def test_scaled_limits_are_respected(limits):
    plan = make_plan(smooth_path(np.random.default_rng(17), speed=0.8))
    config = RetimingConfig(velocity_scale=0.5, acceleration_scale=0.5)
    traj = retime(plan, limits, RATE, config=config)
    rv, ra = dense_ratios(traj, limits)
    assert rv <= 0.5 * TOL and ra <= 0.5 * TOL
    assert traj.duration > retime(plan, limits, RATE).duration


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
