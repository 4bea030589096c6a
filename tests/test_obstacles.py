"""Static obstacles: the QP keeps the robot outside a wall it is asked to reach through."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from dele_wbc.actions import ActionChunk
from dele_wbc.controller import ControllerConfig, WholeBodyController
from dele_wbc.controller.mink_backend import controller_model
from dele_wbc.controller.obstacles import Obstacle, obstacles_from_model
from dele_wbc.errors import ConfigError
from dele_wbc.state import RobotState

WALL = Obstacle(name="test_wall", pos=(0.95, 0.0, 1.0), size=(0.05, 2.0, 1.0))


def _min_distance(robot, config, q_rows):
    model = controller_model(robot, config.obstacles)
    data = mujoco.MjData(model)
    qidx = robot.mujoco_indices_joints_only(model)
    wall = model.geom(WALL.name).id
    robot_geoms = [model.geom(n).id for n in robot.geom_names(config.obstacle_groups)]
    fromto = np.zeros(6)
    worst = np.inf
    for q in q_rows:
        data.qpos[qidx] = q
        mujoco.mj_kinematics(model, data)
        for g in robot_geoms:
            worst = min(worst, mujoco.mj_geomDistance(model, data, g, wall, 1.0, fromto))
    return worst


@pytest.mark.parametrize("backend", ["mink", "placo"])
def test_the_robot_stops_at_the_wall(robot, backend):
    config = ControllerConfig(obstacles=(WALL,))
    a = np.zeros((60, 14))
    a[:, 0] = a[:, 7] = 0.02  # both hands 1.2 m forward: through the wall
    state = RobotState(q=robot.home.copy(), qd=np.zeros(robot.nq), gripper=np.zeros(2))
    plan = WholeBodyController(robot, backend=backend, config=config).plan(ActionChunk.from_array(a), state)
    assert not plan.all_reached and plan.collision_limited.any()
    assert _min_distance(robot, config, plan.q) > config.collision_margin - 2e-3
    # without the obstacle the same chunk drives the robot into the wall's space
    free = WholeBodyController(robot, backend=backend).plan(ActionChunk.from_array(a), state)
    assert _min_distance(robot, config, free.q) < 0.0


def test_obstacles_from_a_scene_model_and_bad_obstacles():
    xml = """<mujoco><worldbody>
      <geom name="wall_a" type="box" pos="1 0 1" size="0.05 1 1"/>
      <geom name="other" type="box" pos="0 3 1" size="0.1 0.1 0.1"/>
      <body name="door"><joint type="hinge"/><geom name="wall_moving" type="box" size="0.1 0.1 0.1"/></body>
    </worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    found = obstacles_from_model(model, ("wall",))
    assert [o.name for o in found] == ["wall_a"]
    assert found[0].pos == pytest.approx((1.0, 0.0, 1.0)) and found[0].size == pytest.approx((0.05, 1.0, 1.0))
    with pytest.raises(ConfigError, match="half sizes"):
        Obstacle(name="x", pos=(0, 0, 0), size=(0.1, 0.0, 0.1))
    with pytest.raises(ConfigError, match=r"ControllerConfig.obstacles\[0\] = .wall. is not an Obstacle"):
        ControllerConfig(obstacles=("wall",))
    with pytest.raises(ConfigError, match="obstacle_groups"):
        ControllerConfig(obstacle_groups=("legs",))


@pytest.mark.parametrize("backend", ["mink", "placo"])
def test_the_chassis_stops_at_a_low_wall(robot, backend):
    """A kerb only the chassis can hit: the base, driven forward by far hand targets, stops at
    the margin. (mink's parent-child rule drops every chassis-world pair: the chassis hangs
    from the world body, where static obstacles live; the pairs are added explicitly.)"""
    kerb = Obstacle(name="test_kerb", pos=(0.55, 0.0, 0.1), size=(0.05, 2.0, 0.1))
    config = ControllerConfig(obstacles=(kerb,), obstacle_groups=("chassis",))
    a = np.zeros((60, 14))
    a[:, 0] = a[:, 7] = 0.02  # both hands 1.2 m forward: the base must follow
    state = RobotState(q=robot.home.copy(), qd=np.zeros(robot.nq), gripper=np.zeros(2))
    plan = WholeBodyController(robot, backend=backend, config=config).plan(ActionChunk.from_array(a), state)
    model = controller_model(robot, config.obstacles)
    data = mujoco.MjData(model)
    qidx = robot.mujoco_indices_joints_only(model)
    chassis = [model.geom(n).id for n in robot.geom_names(("chassis",))]
    fromto = np.zeros(6)
    worst = np.inf
    for q in plan.q:
        data.qpos[qidx] = q
        mujoco.mj_kinematics(model, data)
        worst = min(
            worst, *(mujoco.mj_geomDistance(model, data, g, model.geom("test_kerb").id, 1.0, fromto) for g in chassis)
        )
    assert plan.q[-1, 0] > 0.05  # the base did drive forward
    assert worst > config.collision_margin - 2e-3


def test_an_obstacle_with_its_own_groups_pairs_only_with_them(robot):
    """Per-obstacle groups: a kerb for the chassis only, a wall for the config's groups."""
    from dele_wbc.controller.collision import collision_pairs

    kerb = Obstacle(name="test_kerb", pos=(0.55, 0.0, 0.1), size=(0.05, 2.0, 0.1), groups=("chassis",))
    config = ControllerConfig(obstacles=(WALL, kerb))
    model = controller_model(robot, config.obstacles)
    pairs = collision_pairs(robot, config, model).pairs
    with_kerb = {
        model.geom(a if b == model.geom("test_kerb").id else b).name
        for a, b in pairs
        if model.geom("test_kerb").id in (a, b)
    }
    with_wall = {
        model.geom(a if b == model.geom(WALL.name).id else b).name
        for a, b in pairs
        if model.geom(WALL.name).id in (a, b)
    }
    assert with_kerb == set(robot.geom_names(("chassis",)))
    assert with_wall == set(robot.geom_names(config.obstacle_groups))
    assert "head" in config.obstacle_groups  # the head turns with the gaze: it is kept off walls too
    with pytest.raises(ConfigError, match="unknown groups"):
        ControllerConfig(obstacles=(Obstacle(name="x", pos=(1, 0, 0), size=(0.1, 0.1, 0.1), groups=("legs",)),))
    with pytest.raises(ConfigError, match="groups must be"):
        Obstacle(name="x", pos=(1, 0, 0), size=(0.1, 0.1, 0.1), groups="chassis")


def test_rest_pose_obstacle_takes_a_moving_geom_where_it_rests():
    xml = """<mujoco><worldbody>
      <body name="door" pos="1 0 0"><joint type="hinge" axis="0 0 1" ref="0"/>
        <geom name="leaf" type="box" pos="0 0.4 1" size="0.02 0.4 1"/></body>
      <geom name="ball" type="sphere" size="0.1"/>
    </worldbody></mujoco>"""
    from dele_wbc.controller.obstacles import rest_pose_obstacle

    model = mujoco.MjModel.from_xml_string(xml)
    leaf = rest_pose_obstacle(model, "leaf", "leaf_closed", ("chassis", "torso"))
    assert leaf.name == "leaf_closed" and leaf.groups == ("chassis", "torso")
    assert leaf.pos == pytest.approx((1.0, 0.4, 1.0)) and leaf.size == pytest.approx((0.02, 0.4, 1.0))
    assert obstacles_from_model(model, ("leaf",)) == ()  # it moves: not a static obstacle
    with pytest.raises(ConfigError, match="not a box"):
        rest_pose_obstacle(model, "ball", "b", ("chassis",))
