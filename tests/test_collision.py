"""Collision pairs: distances, mink's rows, the broadphase and the step guard."""

from __future__ import annotations

import mink
import mujoco
import numpy as np
import pytest

from dele_wbc.controller import ControllerConfig
from dele_wbc.controller.collision import CollisionPairs
from dele_wbc.controller.mink_backend import collision_limit, collision_pairs, controller_model


@pytest.fixture(scope="module")
def setup(robot):
    config = ControllerConfig()
    model = controller_model(robot)
    limit = collision_limit(robot, config, model)
    return robot, model, limit, collision_pairs(robot, config, model)


def configurations(robot, n: int, seed: int = 0, spread: float = 0.6):
    """Random in-limit configurations around home; wide enough to bring arms together."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = robot.home + rng.normal(0.0, spread, robot.nq)
        yield np.clip(q, robot.limits.lower, robot.limits.upper)


def at(model, robot, q) -> mink.Configuration:
    conf = mink.Configuration(model)
    full = np.zeros(model.nq)
    full[robot.mujoco_indices_joints_only(model)] = q
    conf.update(full)
    return conf


def test_rows_are_minks_rows(setup):
    """G, h equal mink's compute_qp_inequalities at dt = 1, restricted to its finite rows."""
    robot, model, limit, pairs = setup
    checked = 0
    for q in configurations(robot, 60):
        conf = at(model, robot, q)
        G, h, distance = pairs.rows(conf.data)
        G_ref, h_ref = limit.compute_qp_inequalities(conf, 1.0)
        finite = np.isfinite(h_ref)
        np.testing.assert_array_equal(h, h_ref[finite])
        np.testing.assert_array_equal(G, G_ref[finite])
        assert (distance[~finite] == limit.collision_detection_distance).all()
        checked += int(finite.sum())
    assert checked > 100  # the configurations do bring pairs into range


def test_distances_match_brute_force(setup):
    """The broadphase drops no pair in reach: every distance equals mj_geomDistance, capped."""
    robot, model, _, pairs = setup
    fromto = np.zeros(6)
    for q in configurations(robot, 40, seed=1):
        data = at(model, robot, q).data
        got = pairs.distances(data)
        reach = pairs.guard_reach
        ref = [mujoco.mj_geomDistance(model, data, a, b, reach, fromto) for a, b in pairs.pairs]
        np.testing.assert_array_equal(got, ref)


def test_no_pairs_in_range_gives_empty_rows(robot):
    """A pair far apart: no rows, distances at the cap."""
    model = controller_model(robot)
    left, right = model.geom("astribot_arm_left_palm_collision").id, model.geom("astribot_arm_right_palm_collision").id
    pairs = CollisionPairs(model, [(left, right)], margin=0.02, detection=0.08)
    data = at(model, robot, robot.home).data
    G, h, distance = pairs.rows(data)
    assert G.shape == (0, model.nv) and h.shape == (0,)
    assert distance.tolist() == [0.08]


def test_guard_allows():
    """A pair may close down to margin - tolerance; one already closer may not get closer."""
    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='0.1'/></worldbody></mujoco>")
    guard = CollisionPairs(model, [], margin=0.02, detection=0.08, tolerance=1e-3)
    assert guard.allows(np.array([0.05]), np.array([0.0195]))
    assert not guard.allows(np.array([0.05]), np.array([0.0185]))
    assert guard.allows(np.array([0.01]), np.array([0.01]))
    assert not guard.allows(np.array([0.01]), np.array([0.009]))
