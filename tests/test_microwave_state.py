"""Reading the microwave scene with the robot in it: catch, package inside and lifted, grasps by pads."""

import math

import mujoco
import numpy as np
import pytest

from dele_wbc.robot import load_robot
from dele_wbc.tasks.microwave.config import MicrowaveConfig
from dele_wbc.tasks.microwave.scene import CAVITY, PACKAGE_HALF, TURNTABLE_TOP, add_microwave
from dele_wbc.tasks.microwave.state import (
    MicrowaveModelError,
    box_corners,
    microwave_ids,
    microwave_state,
    package_inside,
)
from dele_wbc.tasks.physics import add_floor, configure_physics

ROBOT = load_robot()
CONFIG = MicrowaveConfig()


@pytest.fixture(scope="module")
def scene():
    spec = ROBOT.build_mujoco_spec()
    configure_physics(spec)
    add_floor(spec)
    add_microwave(spec, CONFIG)
    model = spec.compile()
    return model, microwave_ids(model, ROBOT, CONFIG)


def _data(model):
    data = mujoco.MjData(model)
    idx = ROBOT.mujoco_indices(model)
    data.qpos[idx.qpos] = ROBOT.home
    mujoco.mj_forward(model, data)
    return data


def test_at_rest(scene):
    model, ids = scene
    data = _data(model)
    s = microwave_state(model, data, ids, heating=False)
    assert s.catch_engaged and s.door_angle == 0.0
    assert not s.package_inside and not s.package_lifted and not s.package_touched
    assert s.package_held == (False, False) and s.grip_held == (False, False)
    assert s.safety.strike is None and s.safety.hands == () and s.robot_force == 0.0
    assert ids.strike_radius == pytest.approx(0.35, abs=0.01)
    # the grasp site on the lip, the door's front face 45 mm in front of the cabinet
    assert s.grip_pose[0, 3] == pytest.approx(CONFIG.microwave_x - 0.001 - 0.045 + 0.002)


def test_open_door_is_not_engaged(scene):
    model, ids = scene
    data = _data(model)
    data.qpos[ids.hinge_qpos] = math.radians(2.0)
    mujoco.mj_forward(model, data)
    assert not microwave_state(model, data, ids, heating=False).catch_engaged


def test_package_inside_and_lifted(scene):
    model, ids = scene
    data = _data(model)
    q = model.jnt_qposadr[model.joint("microwave_package_free").id]
    cab = np.array([CONFIG.microwave_x, CONFIG.microwave_y, CONFIG.counter_height])
    data.qpos[q : q + 3] = cab + [0.155, 0.07, TURNTABLE_TOP + PACKAGE_HALF[2] + 0.002]
    mujoco.mj_forward(model, data)
    s = microwave_state(model, data, ids, heating=True)
    assert s.package_inside and s.package_lifted and s.heating
    data.qpos[q] = cab[0] + 0.07  # 5 mm of it sticking out of the opening
    mujoco.mj_forward(model, data)
    assert not microwave_state(model, data, ids, heating=False).package_inside


def test_package_inside_checks_every_corner():
    pose = np.eye(4)
    pose[:3, 3] = [0.155, 0.07, 0.12]
    assert package_inside(box_corners(pose))
    pose[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]  # turned 90 degrees: 150 mm across, still inside
    assert package_inside(box_corners(pose))
    pose[2, 3] = CAVITY[2][1] - 0.05  # its top through the ceiling
    assert not package_inside(box_corners(pose))


def test_a_model_without_the_microwave_raises():
    model = ROBOT.build_mujoco_model()
    with pytest.raises(MicrowaveModelError, match="microwave_door_hinge"):
        microwave_ids(model, ROBOT, CONFIG)
