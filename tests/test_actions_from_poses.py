"""Tests of dele_wbc.actions.from_poses: chunk_from_poses, the inverse of chunk_to_targets.

Round trips poses -> chunk -> targets in every mode (hypothesis too); bounds
are not checked but listed; malformed poses and gripper values raise.
"""

from __future__ import annotations

import math

import hypothesis.extra.numpy as hnp
import numpy as np
import pytest
from actions_helpers import HYPO, MODES, assert_pose_close, pose, random_anchor, rz
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from dele_wbc.actions import (
    ActionChunk,
    ActionSpec,
    ChunkAnchor,
    chunk_from_poses,
    chunk_to_targets,
)
from dele_wbc.errors import ActionError


@pytest.mark.parametrize("mode", MODES)
def test_poses_round_trip(mode):
    rng = np.random.default_rng(6)
    spec = ActionSpec(delta_mode=mode)
    for _ in range(10):
        base = random_anchor(rng).base_pose
        # A random walk of EE poses in the world (small steps, as a dataset has).
        poses = np.empty((31, 2, 4, 4))
        poses[0] = random_anchor(rng).ee_poses
        for k in range(1, 31):
            for arm in range(2):
                dR = Rotation.from_rotvec(rng.normal(scale=0.2, size=3)).as_matrix()
                poses[k, arm] = pose(
                    dR @ poses[k - 1, arm, :3, :3],
                    poses[k - 1, arm, :3, 3] + rng.normal(scale=0.02, size=3),
                )
        chunk = chunk_from_poses(poses, base, np.zeros((30, 2)), spec)
        anchor = ChunkAnchor(ee_poses=poses[0], base_pose=base)
        np.testing.assert_allclose(chunk.to_targets(anchor), poses[1:], rtol=0, atol=1e-9)


def test_chunk_from_poses_skips_bounds_and_reports_violations():
    start = np.stack([np.eye(4), np.eye(4)])
    far = np.stack([pose(p=(0.2, 0, 0)), pose(rz(0.9))])
    chunk = chunk_from_poses(np.stack([start, far]), np.eye(4), [[1, 0]])
    assert_pose_close(chunk.deltas[0, 0], [0.2, 0, 0, 0, 0, 0])
    assert_pose_close(chunk.deltas[0, 1], [0, 0, 0, 0, 0, 0.9])
    assert chunk.violations() == (
        "step 0, left arm, dx = 0.2 exceeds the bound 0.05 m",
        "step 0, right arm, dyaw = 0.9 exceeds the bound 0.5 rad",
    )
    with pytest.raises(ActionError, match=r"dx = 0.2 .*\(and 1 more\)"):
        ActionChunk.from_array(chunk.to_array())


def test_chunk_from_poses_validation():
    poses = np.stack([np.stack([np.eye(4)] * 2)] * 3)
    with pytest.raises(ActionError, match="shape"):
        chunk_from_poses(poses[:1], np.eye(4), np.zeros((0, 2)))
    with pytest.raises(ActionError, match="gripper"):
        chunk_from_poses(poses, np.eye(4), np.zeros((3, 2)))
    with pytest.raises(ActionError, match="step 1, right arm, gripper = 0.7"):
        chunk_from_poses(poses, np.eye(4), [[0, 0], [0, 0.7]])
    soft = chunk_from_poses(poses, np.eye(4), [[0, 0], [0, 0.7]], ActionSpec(strict_gripper=False))
    assert soft.gripper.tolist() == [[0, 0], [0, 1]]
    assert chunk_from_poses(poses, np.eye(4), np.ones((2, 2), bool)).gripper.all()
    bad = poses.copy()
    bad[2, 0, :3, :3] = 0.0
    with pytest.raises(ActionError, match=r"poses\[2, 0\] \(left arm\)"):
        chunk_from_poses(bad, np.eye(4), np.zeros((2, 2)))
    with pytest.raises(ActionError):
        chunk_to_targets(ActionChunk.hold(1), "anchor")


unit = st.floats(-1.0, 1.0, allow_nan=False)


@HYPO
@given(
    mode=st.sampled_from(MODES),
    scaled=hnp.arrays(np.float64, st.tuples(st.integers(1, 12), st.just(2), st.just(6)), elements=unit),
    base_yaw=st.floats(-math.pi, math.pi),
    base_xy=st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
    ee_rpy=hnp.arrays(np.float64, (2, 3), elements=st.floats(-3.1, 3.1)),
    ee_p=hnp.arrays(np.float64, (2, 3), elements=st.floats(-2, 2)),
)
def test_round_trip_hypothesis(mode, scaled, base_yaw, base_xy, ee_rpy, ee_p):
    spec = ActionSpec(delta_mode=mode)
    deltas = scaled * np.array([spec.max_translation] * 3 + [spec.max_rotation] * 3)
    ee = np.stack([pose(Rotation.from_euler("xyz", ee_rpy[i]).as_matrix(), ee_p[i]) for i in range(2)])
    anchor = ChunkAnchor(ee_poses=ee, base_pose=pose(rz(base_yaw), (*base_xy, 0.0)))
    chunk = ActionChunk(deltas, np.zeros((len(deltas), 2)), spec)
    targets = chunk.to_targets(anchor)
    back = chunk_from_poses(np.concatenate([ee[None], targets]), anchor.base_pose, chunk.gripper, spec)
    np.testing.assert_allclose(back.deltas, deltas, rtol=0, atol=1e-9)
    np.testing.assert_allclose(back.to_targets(anchor), targets, rtol=0, atol=1e-9)
