"""Tests of the Pepsi state readers: the can-outside test, the seal, the floor and the
contact bookkeeping on a robot + fridge scene."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from dele_wbc.robot import load_robot
from dele_wbc.tasks.pepsi import PepsiConfig, PepsiModelError, add_fridge, interior_box, pepsi_ids, pepsi_state
from dele_wbc.tasks.pepsi.config import CAN_HALF_HEIGHT, CAN_RADIUS
from dele_wbc.tasks.pepsi.state import can_outside
from dele_wbc.tasks.physics import add_floor, configure_physics

BOX = (np.array([0.8, -0.5, 0.03]), np.array([1.4, 0.0, 1.7]))
UP = np.array([0.0, 0.0, 1.0])


def test_can_outside_uses_the_cans_whole_extent():
    assert not can_outside(np.array([1.0, -0.2, 1.0]), UP, BOX)
    assert not can_outside(np.array([0.8 - CAN_RADIUS + 0.001, -0.2, 1.0]), UP, BOX)  # 1 mm still in
    assert can_outside(np.array([0.8 - CAN_RADIUS - 0.001, -0.2, 1.0]), UP, BOX)
    lying = np.array([1.0, 0.0, 0.0])  # on its side, axis along x: half length sticks out along x
    assert not can_outside(np.array([0.8 - CAN_RADIUS - 0.001, -0.2, 1.0]), lying, BOX)
    assert can_outside(np.array([0.8 - CAN_HALF_HEIGHT - 0.001, -0.2, 1.0]), lying, BOX)


@pytest.fixture(scope="module")
def scene():
    robot = load_robot()
    config = PepsiConfig.sample(2)
    spec = robot.build_mujoco_spec()
    configure_physics(spec)
    add_floor(spec)
    add_fridge(spec, config)
    model = spec.compile()
    return robot, config, model, pepsi_ids(model, robot, config)


def test_state_at_rest_closed_sealed_cans_inside(scene):
    robot, config, model, ids = scene
    data = mujoco.MjData(model)
    data.qpos[robot.mujoco_indices(model).qpos] = robot.home
    for _ in range(50):
        mujoco.mj_step(model, data)
    s = pepsi_state(model, data, ids)
    assert s.seal_engaged and abs(s.door_angle) < 1e-3
    assert not s.can_outside and s.can_other_contact  # standing on the shelf
    assert s.handle_held == (False, False) and s.can_held == (False, False)
    assert s.safety.on_floor is None and s.fridge_force == 0.0
    assert s.gripper_open(0) and s.gripper_open(1)
    np.testing.assert_allclose(s.can_positions[0, 2], config.shelf_height + CAN_HALF_HEIGHT, atol=2e-3)
    lo, hi = interior_box(config)
    assert np.all(s.can_positions > lo) and np.all(s.can_positions < hi)
    assert s == pepsi_state(model, data, ids)  # compares by value (arrays inside)


def test_a_can_dropped_on_the_floor_is_seen_there(scene):
    robot, config, model, ids = scene
    data = mujoco.MjData(model)
    data.qpos[robot.mujoco_indices(model).qpos] = robot.home
    can = model.body("pepsi_can_target").jntadr[0]
    adr = model.jnt_qposadr[can]
    data.qpos[adr : adr + 3] = [0.5, -0.6, CAN_HALF_HEIGHT + 0.002]  # beside the fridge, on the floor
    for _ in range(100):
        mujoco.mj_step(model, data)
    s = pepsi_state(model, data, ids)
    assert s.safety.on_floor == "pepsi_can_target" and s.can_outside and s.can_other_contact


def test_open_door_reads_its_angle_and_no_seal(scene):
    robot, config, model, ids = scene
    data = mujoco.MjData(model)
    data.qpos[ids.hinge_qpos] = math.radians(40.0)
    mujoco.mj_forward(model, data)
    s = pepsi_state(model, data, ids)
    assert s.door_angle == pytest.approx(math.radians(40.0)) and not s.seal_engaged
    # the bar's site moved with the door, its z axis out of the door's outer face
    np.testing.assert_allclose(s.handle_pose[:3, 2], [-math.cos(s.door_angle), -math.sin(s.door_angle), 0], atol=1e-9)


def test_a_model_without_the_fridge_raises_a_typed_error():
    robot = load_robot()
    model = robot.build_mujoco_model()
    with pytest.raises(PepsiModelError, match="pepsi_door_hinge"):
        pepsi_ids(model, robot, PepsiConfig())
