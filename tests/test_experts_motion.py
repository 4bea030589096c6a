"""dele_wbc.experts.motion: rotations about z and the bounded-speed, eased path."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from dele_wbc.experts.motion import chunk_towards, path_towards, rot_z


def test_rot_z_is_a_rotation_about_z():
    R = rot_z(0.3)
    assert R @ np.array([1.0, 0.0, 0.0]) == pytest.approx([np.cos(0.3), np.sin(0.3), 0.0])
    assert R @ R.T == pytest.approx(np.eye(3)) and R[2] == pytest.approx([0, 0, 1])


def test_path_respects_both_speeds_eases_and_rests_on_the_goal():
    start, goal = np.eye(4), np.eye(4)
    goal[:3, 3] = [0.3, 0.0, 0.0]
    goal[:3, :3] = rot_z(1.0)
    rate, speed, angular = 30.0, 0.25, 0.8
    poses = path_towards(start, goal, 120, rate, speed, angular)
    assert poses.shape == (120, 4, 4)
    assert poses[-1] == pytest.approx(goal)  # 1.25 s at 0.8 rad/s: reached within the 4 s chunk
    steps = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1) * rate
    turns = (
        np.array(
            [
                (Rotation.from_matrix(b) * Rotation.from_matrix(a).inv()).magnitude()
                for a, b in zip(poses[:-1, :3, :3], poses[1:, :3, :3], strict=True)
            ]
        )
        * rate
    )
    # the cubic ease peaks at 1.5x the mean rate; the slower bound (rotation here) sets the duration
    assert turns.max() <= 1.5 * angular + 1e-6 and steps.max() <= 1.5 * speed + 1e-6
    assert steps[0] < 0.2 * steps.max() and np.all(np.diff(steps[:10]) > 0)  # a smooth start


def test_chunk_towards_moves_both_hands_on_their_paths_and_holds_the_bits():
    from types import SimpleNamespace

    from dele_wbc.actions import ChunkAnchor
    from dele_wbc.controller import chassis_pose

    cfg = SimpleNamespace(horizon=20, action_rate=30.0, speed=0.3, angular_speed=0.8)
    ee = np.stack([np.eye(4), np.eye(4)])
    ee[0, :3, 3], ee[1, :3, 3] = [0.5, 0.2, 1.0], [0.5, -0.2, 1.0]
    goals = ee.copy()
    goals[0, :3, 3] += [0.1, 0.0, 0.0]
    goals[1, :3, :3] = rot_z(0.3)
    base = chassis_pose(np.array([0.1, -0.2, 0.05]))
    chunk = chunk_towards(ee, goals, (1, 0), base, cfg)
    assert chunk.horizon == 20 and np.array_equal(chunk.gripper, np.tile([1, 0], (20, 1)))
    targets = chunk.to_targets(ChunkAnchor(ee_poses=ee, base_pose=base))
    for arm in (0, 1):
        want = path_towards(ee[arm], goals[arm], 20, 30.0, 0.3, 0.8)
        # the deltas' round trip through the chassis frame: a few roundings of values near 1
        np.testing.assert_allclose(targets[:, arm], want, atol=64 * np.finfo(float).eps, rtol=0)
