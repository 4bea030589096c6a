"""The plain mink loop of ``benchmarks/bench_wbc.py``: the controller's problem, written with mink alone."""

from __future__ import annotations

import sys
from pathlib import Path

import mink
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

from plain_mink import PairLimit, RawMink  # noqa: E402

from dele_wbc.actions import ActionChunk  # noqa: E402
from dele_wbc.controller import ControllerConfig, WholeBodyController  # noqa: E402
from dele_wbc.controller.collision import collision_limit  # noqa: E402
from dele_wbc.controller.obstacles import Obstacle  # noqa: E402
from dele_wbc.state import RobotState  # noqa: E402

# a wall ahead of the robot, its face 16 cm before the hands at home (about 0.42 m ahead)
WALL = Obstacle(name="bench_wall", pos=(0.6, 0.0, 0.8), size=(0.02, 0.6, 0.8))


@pytest.fixture(scope="module")
def robot():
    from dele_wbc.robot import load_robot

    return load_robot()


def test_pair_limit_keeps_the_pairs_mink_drops(robot):
    """The chassis hangs from the world body, so mink's parent-child rule drops its pairs
    with a world-body obstacle; the plain loop's limit holds them, as the backend does."""
    config = ControllerConfig(obstacles=(WALL,))
    raw = RawMink(robot, config)
    model = raw.model
    limit = raw.limits[-1]
    assert isinstance(limit, PairLimit)
    chassis_wall = tuple(model.geom(name).id for name in (robot.geom_names(("chassis",))[0], "bench_wall"))
    assert chassis_wall in set(limit.geom_id_pairs)
    assert chassis_wall not in {tuple(p) for p in collision_limit(robot, config, model).geom_id_pairs}
    assert len(limit.geom_id_pairs) == raw.n_pairs == limit.max_num_contacts


def test_without_obstacles_the_pairs_are_minks_own(robot):
    raw = RawMink(robot, ControllerConfig())
    own = mink.CollisionAvoidanceLimit(raw.model, list(robot.collision_pairs))
    assert set(raw.limits[-1].geom_id_pairs) == set(own.geom_id_pairs)


@pytest.mark.parametrize("gaze", [False, True])
def test_plain_loop_plans_what_the_controller_plans(robot, gaze):
    """A hand driven at the wall: the collision rows stop it, the step guard never shortens
    a step, and the waypoints are the controller's (the same QPs by another call path)."""
    config = ControllerConfig(gaze=gaze, obstacles=(WALL,), collision_recovery=0.0)  # mink's rows exactly
    deltas = np.zeros((60, 14))
    deltas[:, 0] = 0.002  # left hand forward, 12 cm over the chunk
    deltas[:, 8] = -0.002  # right hand sideways
    chunk = ActionChunk.from_array(deltas)
    state = RobotState(q=robot.home.copy(), qd=np.zeros(robot.nq), gripper=np.zeros(2), robot=robot.name)
    plan = WholeBodyController(robot, "mink", config).plan(chunk, state)
    q = RawMink(robot, config).plan(chunk, robot.home)
    assert plan.collision_limited.any() and not plan.reached.all()  # the wall held the left hand
    if gaze:  # the gaze moved the head: the plain loop's head follows the same target
        assert np.abs(plan.q[-1, robot.group_index("head")] - robot.home[robot.group_index("head")]).max() > 1e-3
    # two QP solvers agree to about the square root of the precision on each solve
    np.testing.assert_allclose(q, plan.q, rtol=0, atol=np.sqrt(np.finfo(float).eps) * np.abs(plan.q).max())
