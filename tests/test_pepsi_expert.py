"""A short closed loop of the Pepsi expert: strict chunks, and within a few chunks the
right hand holds the pull bar and breaks the seal (the full 20-trial evaluation is
``examples/run_task.py --task pepsi``, not a test)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dele_wbc.actions import ActionChunk, ActionSpec
from dele_wbc.experts import PepsiExpert
from dele_wbc.experts.pepsi import PHASES, grasp_pose
from dele_wbc.tasks import make_env


def test_grasp_pose_approaches_along_its_heading_with_horizontal_fingers():
    T = grasp_pose(np.array([1.0, 2.0, 3.0]), math.radians(30.0))
    np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(-T[:3, 1], [math.cos(math.radians(30)), math.sin(math.radians(30)), 0], atol=1e-12)
    assert abs(T[2, 0]) < 1e-12  # the closing direction is horizontal
    np.testing.assert_allclose(T[:3, 3], [1, 2, 3])


@pytest.mark.slow
def test_a_few_chunks_grasp_the_bar_and_break_the_seal(robot):
    env = make_env("pepsi", seed=1, robot=robot, image_size=None, n_exec=30)
    obs, info = env.reset(seed=1)
    expert = PepsiExpert()
    expert.reset(1)
    strict = ActionSpec(on_violation="reject", strict_gripper=True)
    for _ in range(7):
        chunk = expert.act(obs, info)
        ActionChunk.from_array(chunk.to_array(), strict)  # every chunk within the interface's bounds
        obs, _, terminated, truncated, info = env.step(chunk)
        assert not (terminated or truncated) and info["fault"] is None
    assert info["stage"] >= 1  # the bar held between the right pads for 0.2 s
    assert info["pepsi"].handle_held[1]
    assert info["pepsi"].door_angle > math.radians(3.0)  # past the seal's reach: it broke
    assert PHASES.index(expert.phase) == PHASES.index("pull")
    assert info["status"].peak_force < 100.0
    env.close()
