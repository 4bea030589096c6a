"""mink backend: its QP is mink's (objective, boxes, rows), and its compiled kernels.

The controller's behaviour (tracking, limits, best effort) is tested in
``test_controller.py``, its collision avoidance in ``test_collision.py``; here the
backend's assembly is held to mink's own objects at the same configurations.
"""

from __future__ import annotations

import mink
import numpy as np
import pytest

from dele_wbc.controller import ControllerConfig
from dele_wbc.controller.backend import pose_errors
from dele_wbc.controller.mink_backend import (
    CONFIGURATION_GAIN,
    MinkBackend,
    active_bounds,
    posture_costs,
)

DT = 1.0 / 90.0


@pytest.fixture(scope="module")
def backend(robot):
    return MinkBackend(robot, ControllerConfig())


def configurations(robot, n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = robot.home + rng.normal(0.0, 0.3, robot.nq)
        yield np.clip(q, robot.limits.lower, robot.limits.upper)


def targets_near(backend, rng) -> np.ndarray:
    """The current tool poses moved by a few cm and degrees."""
    poses = backend.ee_poses()
    for T in poses:
        T[:3, 3] += rng.uniform(-0.03, 0.03, 3)
        angle = rng.uniform(-0.1, 0.1, 3)
        T[:3, :3] = mink.SO3.exp(angle).as_matrix() @ T[:3, :3]
    return poses


def mink_objective(robot, backend, config, q_full, targets):
    """H, c of mink's own tasks (FrameTask x2, PostureTask, DampingTask) and LM damping."""
    model = backend.model
    conf = mink.Configuration(model)
    conf.update(q_full)
    nv = model.nv
    H = config.damping * np.eye(nv)
    c = np.zeros(nv)
    for site, T in zip(robot.ee_sites, targets, strict=True):
        task = mink.FrameTask(
            site, "site", position_cost=config.position_cost, orientation_cost=config.orientation_cost, lm_damping=0.0
        )
        task.set_target(mink.SE3.from_matrix(T))
        objective = task.compute_qp_objective(conf)
        H += objective.H
        c += objective.c
    cost = np.zeros(nv)
    cost[backend._qidx] = posture_costs(robot, config)
    posture = mink.PostureTask(model, cost=cost)
    posture.set_target(backend._posture_target)
    damping = np.zeros(nv)
    damping[backend._qidx[robot.group_index("chassis")]] = config.chassis_damping
    for task in (posture, mink.DampingTask(model, damping)):
        objective = task.compute_qp_objective(conf)
        H += objective.H
        c += objective.c
    return H, c


def test_objective_is_minks(robot, backend):
    """H, c equal the sum of mink's task objectives, to rounding."""
    rng = np.random.default_rng(1)
    for q in configurations(robot, 20):
        backend.reset(q)
        targets = targets_near(backend, rng)
        H, c, _, _ = backend._objective(targets, DT)
        H_ref, c_ref = mink_objective(robot, backend, backend.config, backend.data.qpos.copy(), targets)
        np.testing.assert_allclose(H, H_ref, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(c, c_ref, rtol=1e-12, atol=1e-12)


def test_bounds_are_minks_limits(robot, backend):
    """lb, ub equal mink's ConfigurationLimit and VelocityLimit, as boxes on dq."""
    model = backend.model
    velocity = mink.VelocityLimit(model, dict(zip(robot.joint_names, robot.limits.velocity, strict=True)))
    configuration = mink.ConfigurationLimit(model, gain=CONFIGURATION_GAIN)
    for q in configurations(robot, 20, seed=2):
        backend.reset(q)
        _, _, lb, ub = backend._objective(backend.ee_poses(), DT)
        conf = mink.Configuration(model)
        conf.update(backend.data.qpos.copy())
        upper, lower = np.full(model.nv, np.inf), np.full(model.nv, -np.inf)
        for limit in (velocity, configuration):
            G, h = limit.compute_qp_inequalities(conf, DT)
            # each row is +-e_i dq <= h_i, on mink's QP variable, the displacement dq
            for row, bound in zip(G, h, strict=True):
                i = int(np.flatnonzero(row)[0])
                if row[i] > 0:
                    upper[i] = min(upper[i], bound / row[i])
                else:
                    lower[i] = max(lower[i], bound / row[i])
        np.testing.assert_allclose(ub, upper, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(lb, lower, rtol=1e-12, atol=1e-15)


def test_pose_errors_kernel_matches_numpy(robot, backend):
    rng = np.random.default_rng(3)
    for q in configurations(robot, 10, seed=3):
        backend.reset(q)
        targets = targets_near(backend, rng)
        dp, dr = backend.pose_errors(targets)
        dp_ref, dr_ref = pose_errors(backend.ee_poses(), targets)
        np.testing.assert_allclose(dp, dp_ref, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(dr, dr_ref, rtol=1e-9, atol=1e-12)


def test_active_bounds():
    lb, ub = -np.ones(3), np.ones(3)
    no_rows = np.zeros((0, 3))
    assert active_bounds(np.zeros(3), lb, ub, no_rows, np.zeros(0), 1e-6) == (False, False)
    assert active_bounds(np.array([0.0, 1.0, 0.0]), lb, ub, no_rows, np.zeros(0), 1e-6) == (True, False)
    assert active_bounds(np.array([-1.0 + 1e-7, 0.0, 0.0]), lb, ub, no_rows, np.zeros(0), 1e-6)[0]
    G, h = np.array([[1.0, 1.0, 0.0]]), np.array([0.5])
    assert active_bounds(np.array([0.25, 0.25, 0.0]), lb, ub, G, h, 1e-6) == (False, True)
    assert active_bounds(np.array([0.2, 0.2, 0.0]), lb, ub, G, h, 1e-6) == (False, False)


def test_construction_warms_up_and_leaves_home(robot):
    """The warm-up solve (numba compiles there) leaves the backend at home."""
    fresh = MinkBackend(robot, ControllerConfig())
    np.testing.assert_array_equal(fresh.q, robot.home)
