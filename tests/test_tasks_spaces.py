"""dele_wbc.tasks.spaces: the observation space's keys and the chunk bounds' shape."""

import numpy as np
import pytest

from dele_wbc.actions import ActionSpec, DeltaMode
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


def test_action_bounds_in_each_delta_mode():
    low, high = action_bounds(ActionSpec(max_translation=0.02, max_rotation=0.1), 4)
    assert high.shape == (4, 14) and np.all(high[:, 0] == 0.02) and np.all(low[:, 10] == -0.1)
    low, high = action_bounds(ActionSpec(max_rotation=2.0, delta_mode=DeltaMode.CHUNK_RELATIVE), 3)
    assert list(high[:, 7]) == pytest.approx([0.05, 0.10, 0.15])  # offsets from the chunk start
    assert list(high[:, 3]) == pytest.approx([2.0, np.pi, np.pi])
    assert np.all(low[:, 6] == 0.0) and np.all(high[:, 13] == 1.0)
