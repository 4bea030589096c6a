"""Tests of dele_wbc.retiming.toppra_stage: its passes equal toppra's; a failing stage makes retime fall back."""

from __future__ import annotations

import numpy as np
import pytest
import toppra.algorithm
import toppra.constraint
from retiming_helpers import HORIZON, RATE, assert_within_limits, make_limits, make_plan, smooth_path
from scipy.interpolate import CubicSpline

from dele_wbc.limits import JointLimits
from dele_wbc.retiming import retime, toppra_stage


@pytest.fixture(scope="module")
def limits() -> JointLimits:
    return make_limits()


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
    monkeypatch.setattr(toppra_stage, "controllable_sets", lambda solver: None)
    _check_fallback(limits, np.random.default_rng(11))


def test_toppra_raising_falls_back(limits, monkeypatch):
    def boom(*args):
        raise RuntimeError("solver exploded")

    monkeypatch.setattr(toppra_stage, "forward_pass", boom)
    _check_fallback(limits, np.random.default_rng(12))


def test_toppra_nan_falls_back(limits, monkeypatch):
    original = toppra_stage.forward_pass

    def nan_result(*args):
        return np.full_like(original(*args), np.nan)

    monkeypatch.setattr(toppra_stage, "forward_pass", nan_result)
    _check_fallback(limits, np.random.default_rng(13))


def test_collapsed_toppra_result_is_replaced(limits, monkeypatch):
    # A path velocity that TOPP-RA let collapse (here: forced to 1e-3) would take
    # minutes; the faster fallback is used instead.
    original = toppra_stage.forward_pass

    def collapsed(*args):
        xs = original(*args)
        xs[1:-1] = np.minimum(xs[1:-1], 1e-6)
        return xs

    monkeypatch.setattr(toppra_stage, "forward_pass", collapsed)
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
    path = toppra_stage.SplinePath(CubicSpline(np.arange(HORIZON + 1) / RATE, q, bc_type="natural"))
    grid = np.linspace(0.0, HORIZON / RATE, 2 * HORIZON + 1)
    x_max = np.ones(len(grid))
    x_max[-1] = 0.0
    constraints = [
        toppra.constraint.JointVelocityConstraint(limits.velocity),
        toppra.constraint.JointAccelerationConstraint(limits.acceleration),
    ]
    ours = toppra_stage.toppra_profile(path, grid, x_max, sd_start, constraints, retry_start=False)
    algo = toppra.algorithm.TOPPRA(
        [*constraints, toppra_stage.PathVelocityCap(x_max)], path, gridpoints=grid, solver_wrapper="seidel"
    )
    _, sd_ref, _ = algo.compute_parameterization(sd_start, 0.0)
    if sd_start > 1.0:  # above the cap: not controllable, for both
        assert ours is None and sd_ref is None
        return
    assert ours is not None and sd_ref is not None
    assert np.all(ours[1:-1] > 0)  # it moved: a real profile, not the cap alone
    np.testing.assert_array_equal(ours, np.clip(sd_ref, 0.0, 1.0))
