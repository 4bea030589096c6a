"""Execution on the bare robot in MuJoCo: a retimed chunk is tracked closely."""

from __future__ import annotations

import numpy as np
import pytest

from dele_wbc.actions import ActionChunk
from dele_wbc.controller import WholeBodyController
from dele_wbc.execution import MujocoRobot, execute
from dele_wbc.retiming import retime


@pytest.fixture(scope="module")
def setup(robot):
    return WholeBodyController(robot), MujocoRobot(robot)


def _chunk():
    a = np.zeros((60, 14))
    a[:, 0] = 0.003  # left hand forward 18 cm over the chunk
    a[:, 3] = 0.005  # and rolls
    a[:, 7 + 1] = -0.002  # right hand to the right
    a[:, 7 + 2] = 0.002  # and up
    return ActionChunk.from_array(a)


def test_bare_robot_tracks_a_retimed_chunk_within_5_mm(robot, setup):
    controller, sim = setup
    sim.reset()
    plan = controller.plan(_chunk(), sim.read_state())
    assert plan.all_reached
    trajectory = retime(plan, robot.limits, 30.0)
    log = execute(sim, trajectory, fk=sim.fk, duration=trajectory.duration + 0.3)
    worst = log.ee_position_error.max()
    assert worst < 5e-3, f"largest EE tracking error {worst * 1e3:.2f} mm"
    # and it ends where the plan ends
    final = controller.ee_poses(plan.q[-1])
    assert np.allclose(log.ee_meas[-1][:, :3, 3], final[:, :3, 3], atol=2e-3)


def test_receding_horizon_cut_and_gripper_commands(robot, setup):
    controller, sim = setup
    sim.reset()
    chunk = ActionChunk.from_array(np.zeros((60, 14)) + np.r_[np.zeros(6), 1.0, np.zeros(7)])
    plan = controller.plan(chunk, sim.read_state())
    cut = retime(plan, robot.limits, 30.0).cut(30)
    log = execute(sim, cut)
    assert cut.duration == pytest.approx(1.0, rel=0.05)
    assert np.all(log.gripper_cmd[-1] == [1, 0])
    assert sim.read_state().gripper[0] > 0.02, "the left gripper closed"
    assert np.isnan(log.ee_cmd).all(), "no fk given: commanded EE track is NaN"


def test_on_step_can_stop_execution(robot, setup):
    controller, sim = setup
    sim.reset()
    plan = controller.plan(_chunk(), sim.read_state())
    trajectory = retime(plan, robot.limits, 30.0)
    log = execute(sim, trajectory, on_step=lambda t: t >= 0.1)
    assert log.t[-1] == pytest.approx(0.1, abs=sim.servo_dt)


def test_read_scene_gives_the_bodies_poses_and_what_a_hand_carries(robot):
    """Poses as MuJoCo has them; a free box counts as carried only while a hand touches it."""
    import mujoco

    spec = robot.build_mujoco_spec()
    box = spec.worldbody.add_body()
    box.name = "test_box"
    box.pos = [3.0, 0.0, 0.5]
    box.add_freejoint()
    geom = box.add_geom()
    geom.type = mujoco.mjtGeom.mjGEOM_BOX
    geom.size = [0.05, 0.05, 0.05]
    model = spec.compile()
    sim = MujocoRobot(robot, model)
    sim.reset(robot.home)
    scene = sim.read_scene(("test_box",))
    b = model.body("test_box").id
    np.testing.assert_array_equal(scene.pos[0], sim.data.xpos[b])
    np.testing.assert_array_equal(scene.quat[0], sim.data.xquat[b])
    assert scene.carried == frozenset()
    # put the box on the left palm: touched by a hand, it is carried
    palm = model.geom(robot.hand_geoms("left")[-1]).id
    adr = model.jnt_qposadr[model.body_jntadr[b]]
    sim.data.qpos[adr : adr + 3] = sim.data.geom_xpos[palm]
    mujoco.mj_forward(model, sim.data)
    assert sim.read_scene(("test_box",)).carried == frozenset({"test_box"})
    with pytest.raises(KeyError):
        sim.read_scene(("no_such_body",))
