"""The scripted microwave expert: strict-valid chunks, and a short closed loop that opens the door."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from dele_wbc.actions import ActionChunk, ActionSpec
from dele_wbc.experts import MicrowaveExpert
from dele_wbc.experts.microwave import tool_pose
from dele_wbc.tasks import make_env


def test_tool_pose_axes_and_the_nearer_sign():
    ref = np.eye(3)
    T = tool_pose([0.1, 0.2, 0.3], approach=[2.0, 0.0, 0.0], closing=[0.1, 1.0, 0.0], reference=ref)
    assert T[:3, 1] == pytest.approx([-1.0, 0.0, 0.0])  # -y along the approach
    assert abs(T[:3, 0] @ [0.0, 1.0, 0.0]) == pytest.approx(1.0)  # x along the closing axis, made orthogonal
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)
    flipped = tool_pose([0, 0, 0], [1, 0, 0], [0, -1, 0], reference=T)
    assert flipped[:3, :3] == pytest.approx(T[:3, :3])  # the sign nearest the reference wins
    angle = (Rotation.from_matrix(flipped[:3, :3]) * Rotation.from_matrix(T[:3, :3]).inv()).magnitude()
    assert angle == pytest.approx(0.0, abs=1e-9)


@pytest.mark.slow
def test_closed_loop_pulls_the_door_open_with_strict_chunks():
    env = make_env("microwave", image_size=None, n_exec=15)
    obs, info = env.reset(seed=1)
    expert = MicrowaveExpert()
    left, right = [], []
    for _ in range(15):  # 7.5 s of the expert
        chunk = expert.act(obs, info)
        assert isinstance(chunk, ActionChunk) and chunk.horizon == 60
        assert not chunk.violations(), chunk.violations()
        ActionChunk.from_array(chunk.to_array(), ActionSpec())  # a learned policy's strict validator
        left.append(expert.left)
        right.append(expert.right)
        obs, _, terminated, _, info = env.step(chunk)
        assert info["fault"] is None and not terminated
    assert left[0] == "reach" and right[0] == "reach"
    assert "pull" in left and "grasp" in right, (left, right)
    assert info["microwave"].door_angle > 0.1  # the catch let go, the door swings open
    assert info["microwave"].grip_held[0]  # held by the left gripper's pads
    assert info["microwave"].package_held[1]  # the right gripper holds the package
    env.close()


def test_reset_restarts_the_script():
    expert = MicrowaveExpert()
    expert.left, expert.right = "rest", "done"
    expert.reset(3)
    assert (expert.left, expert.right) == ("reach", "reach")
