"""dele_wbc.tasks.spaces: the observation space's keys and the chunk bounds' shape."""

import numpy as np

from dele_wbc.actions import ActionSpec
from dele_wbc.tasks.spaces import CAMERA_KEYS, action_bounds, observation_space


def test_observation_space_declares_state_text_views_and_extras(robot):
    import gymnasium as gym

    extra = {"heating": gym.spaces.Discrete(2)}
    space = observation_space(robot, (32, 48), extra)
    assert set(space) == {"q", "qd", "ee_poses", "gripper", "instruction", "images", "heating"}
    assert tuple(space["images"]) == CAMERA_KEYS and space["images"]["head"].shape == (32, 48, 3)
    assert space["q"].shape == (robot.nq,) and space["images"]["head"].dtype == np.uint8
    assert "images" not in observation_space(robot, None, {})


def test_action_bounds_shape_and_gripper_range():
    low, high = action_bounds(ActionSpec(), 60)
    assert low.shape == high.shape == (60, 14)
    assert (low[:, [6, 13]] == 0).all() and (high[:, [6, 13]] == 1).all() and (low < high).all()
