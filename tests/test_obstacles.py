"""Obstacles: the QP keeps the robot off the scene, static and moving, where it is asked to go through it."""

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
    found = obstacles_from_model(model, ("wall",), hand_contacts=("wall_m",))
    assert [(o.name, o.body, o.hands_touch) for o in found] == [("wall_a", None, False), ("wall_moving", "door", True)]
    assert found[0].pos == pytest.approx((1.0, 0.0, 1.0)) and found[0].size == pytest.approx((0.05, 1.0, 1.0))
    with pytest.raises(ConfigError, match="sizes must be positive"):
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
    (moving,) = obstacles_from_model(model, ("leaf",))  # it moves: fixed to its body
    assert moving.body == "door" and moving.pos == pytest.approx((0.0, 0.4, 1.0))
    with pytest.raises(ConfigError, match="not a box"):
        rest_pose_obstacle(model, "ball", "b", ("chassis",))


# --------------------------------------------------------------------------- the scene, moving parts included

GROUPS = ("chassis", "torso", "head", "arm_left", "arm_right")
FORWARD = np.zeros((60, 14))
FORWARD[:, 0] = FORWARD[:, 7] = 0.02  # both hands 1.2 m forward: the base, torso and arms all follow


def _group_front(robot, group):
    """The x of the group's foremost point at home, and its z span (world frame, robot at the origin)."""
    model = controller_model(robot)
    data = mujoco.MjData(model)
    data.qpos[robot.mujoco_indices_joints_only(model)] = robot.home
    mujoco.mj_kinematics(model, data)
    ids = [model.geom(n).id for n in robot.geom_names((group,))]
    if group.startswith("arm_"):  # the arm without its hand: the hand may reach through
        hands = set(robot.hand_geoms(group.removeprefix("arm_")))
        ids = [g for g in ids if model.geom(g).name not in hands]
    front = max(data.geom_xpos[g, 0] + model.geom_rbound[g] for g in ids)
    z = [data.geom_xpos[g, 2] for g in ids]
    return front, min(z), max(z)


def _scene_with_leaf(robot, group):
    """The robot and a hinged leaf (a moving box) 5 cm in front of ``group``, 2 m wide and
    from the floor to above the head, so that no link can go round it; the leaf does not
    collide in the physics (only the controller keeps off it)."""
    front, _, _ = _group_front(robot, group)
    z_low, z_high = 0.0, 2.0
    spec = robot.build_mujoco_spec()
    hinge = spec.worldbody.add_body()
    hinge.name = "test_leaf_body"
    hinge.pos = [front + 0.07, -1.0, 0.0]
    joint = hinge.add_joint()
    joint.type = mujoco.mjtJoint.mjJNT_HINGE
    joint.axis = [0, 0, 1]
    joint.damping = [1e3, 0.0, 0.0]
    leaf = hinge.add_geom()
    leaf.name = "test_leaf"
    leaf.type = mujoco.mjtGeom.mjGEOM_BOX
    leaf.size = [0.02, 1.0, (z_high - z_low) / 2 + 0.05]
    leaf.pos = [0.0, 1.0, (z_high + z_low) / 2]
    leaf.contype = leaf.conaffinity = 0
    return spec.compile()


def _executed_min_distance(robot, model, group, chunk, config):
    """Run ``chunk`` through the pipeline in MuJoCo; the least distance of the group's geoms
    (the hand's left out for an arm) from the leaf over every physics step."""
    from dele_wbc.chunk_pipeline import ChunkPipeline
    from dele_wbc.execution import MujocoRobot

    data = mujoco.MjData(model)
    sim = MujocoRobot(robot, model, data)
    sim.reset(robot.home)
    controller = WholeBodyController(robot, config=config)
    pipeline = ChunkPipeline(
        robot, controller, sim, action_spec=chunk.spec, horizon=60, n_exec=60, action_rate=config.action_rate
    )
    names = set(robot.geom_names((group,)))
    if group.startswith("arm_"):
        names -= set(robot.hand_geoms(group.removeprefix("arm_")))
    ids = [model.geom(n).id for n in names]
    leaf = model.geom("test_leaf").id
    fromto = np.zeros(6)
    worst = [np.inf]

    def on_step(t, bits):
        worst[0] = min(worst[0], *(mujoco.mj_geomDistance(model, data, g, leaf, 1.0, fromto) for g in ids))
        return False

    pipeline.run(chunk, on_step=on_step)
    return worst[0]


@pytest.mark.slow
@pytest.mark.parametrize("recovery", [0.0, ControllerConfig().collision_recovery], ids=["held", "recovered"])
@pytest.mark.parametrize("group", GROUPS)
def test_each_link_group_stops_at_a_moving_leaf_in_the_executed_motion(robot, group, recovery):
    """A chunk that drives ``group`` into a hinged leaf: tracked from the measured scene, the
    leaf holds the group off in MuJoCo's executed motion, whether a pair inside the margin
    is held there or moved back out; without it the same chunk runs the group through the
    leaf."""
    model = _scene_with_leaf(robot, group)
    # an arm's hand may touch the leaf, as a task's hands do what they push: its links must stop
    leaf = obstacles_from_model(model, ("test_leaf",), ("test_leaf",) if group.startswith("arm_") else ())
    assert leaf[0].body == "test_leaf_body"
    chunk = ActionChunk.from_array(FORWARD)
    config = ControllerConfig(obstacles=leaf, obstacle_groups=(group,), collision_recovery=recovery)
    free = _executed_min_distance(robot, model, group, chunk, ControllerConfig())
    kept = _executed_min_distance(robot, model, group, chunk, config)
    assert free < 0.0  # the chunk does drive the group through the leaf
    # the plan keeps the margin; execution tracks it within a few millimetres (the servo's lag)
    assert kept > 0.5 * config.collision_margin, kept


def _scene_poses(model, data, body):
    from dele_wbc.state import ScenePoses

    mujoco.mj_kinematics(model, data)
    b = model.body(body).id
    return ScenePoses(bodies=(body,), pos=data.xpos[[b]].copy(), quat=data.xquat[[b]].copy())


def test_a_part_that_moves_between_plans_is_kept_off_at_its_new_pose(robot):
    """The leaf swings towards the arm between two plans: the second plan keeps the margin
    from the leaf where it is now, not where it was."""
    group = "arm_right"
    model = _scene_with_leaf(robot, group)
    data = mujoco.MjData(model)
    config = ControllerConfig(obstacles=obstacles_from_model(model, ("test_leaf",)), obstacle_groups=(group,))
    controller = WholeBodyController(robot, config=config)
    ctrl_model = controller.backend.model
    leaf = ctrl_model.geom("test_leaf").id
    ids = [ctrl_model.geom(n).id for n in set(robot.geom_names((group,))) - set(robot.hand_geoms("right"))]
    state = RobotState(q=robot.home.copy(), qd=np.zeros(robot.nq), gripper=np.zeros(2))
    chunk = ActionChunk.from_array(FORWARD)
    hinge = model.joint(model.body("test_leaf_body").jntadr[0]).qposadr[0]
    fromto = np.zeros(6)
    for angle in (0.0, 0.03):  # the leaf swings about 2.5 cm towards the right arm
        data.qpos[hinge] = angle
        scene = _scene_poses(model, data, "test_leaf_body")
        plan = controller.plan(chunk, state, scene)
        check = mujoco.MjData(ctrl_model)
        check.mocap_pos[0], check.mocap_quat[0] = scene.pos[0], scene.quat[0]
        qidx = robot.mujoco_indices_joints_only(ctrl_model)
        worst = np.inf
        for q in plan.q:
            check.qpos[qidx] = q
            mujoco.mj_kinematics(ctrl_model, check)
            worst = min(worst, *(mujoco.mj_geomDistance(ctrl_model, check, g, leaf, 1.0, fromto) for g in ids))
        assert plan.collision_limited.any()
        assert worst > config.collision_margin - controller.backend.collision.tolerance, (angle, worst)
    # without a scene the moving leaf is nowhere: the same chunk runs into its pose
    unseen = controller.plan(chunk, state)
    assert not unseen.collision_limited.any() or np.abs(unseen.q - plan.q).max() > 1e-3


def test_hands_may_touch_what_the_task_names_and_every_other_link_keeps_off(robot):
    """``hands_touch``: the hands' geoms leave the obstacle's pairs; the arm links keep theirs."""
    from dele_wbc.controller.collision import collision_pairs

    leaf = Obstacle(name="test_leaf", pos=(0.8, 0.0, 1.0), size=(0.02, 1.0, 1.0), body="leaf", hands_touch=True)
    config = ControllerConfig(obstacles=(leaf,))
    model = controller_model(robot, config.obstacles)
    paired = {
        model.geom(a).name for a, b in collision_pairs(robot, config, model).pairs if b == model.geom(leaf.name).id
    }
    hands = set(robot.hand_geoms("left")) | set(robot.hand_geoms("right"))
    assert paired == set(robot.geom_names(config.obstacle_groups)) - hands
    assert hands and not paired & hands


def test_far_or_unseen_moving_obstacles_leave_the_plan_as_without_them(robot):
    """No pair near: the waypoints equal those of a controller without obstacles (1e-9), with a
    tracked body 10 m away and with no scene at all (a moving obstacle is parked until measured)."""
    from dele_wbc.state import ScenePoses

    leaf = Obstacle(name="test_leaf", pos=(0.0, 0.0, 0.0), size=(0.02, 1.0, 1.0), body="leaf")
    state = RobotState(q=robot.home.copy(), qd=np.zeros(robot.nq), gripper=np.zeros(2))
    a = np.zeros((60, 14))
    a[:, 0] = a[:, 7] = 0.005
    a[:, 2] = -0.003
    chunk = ActionChunk.from_array(a)
    bare = WholeBodyController(robot).plan(chunk, state)
    tracked = WholeBodyController(robot, config=ControllerConfig(obstacles=(leaf,)))
    far = ScenePoses(bodies=("leaf",), pos=np.array([[10.0, 0.0, 1.0]]), quat=np.array([[1.0, 0.0, 0.0, 0.0]]))
    for scene in (far, None):
        np.testing.assert_allclose(tracked.plan(chunk, state, scene).q, bare.q, rtol=0, atol=1e-9)
    from dele_wbc.errors import ControllerError

    with pytest.raises(ControllerError, match="ScenePoses"):
        tracked.plan(chunk, state, {"leaf": (0, 0, 0)})
