"""Tests of dele_wbc.actions.targets: chunk_to_targets, the DeltaMode recursions.

Hand-worked cases (composition, base-frame axes under a yawed base, EE-frame
axes, chunk-relative independence) and an independent scipy oracle.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from actions_helpers import MODES, assert_pose_close, col, pose, random_anchor, random_deltas, raw, rx, ry, rz
from scipy.spatial.transform import Rotation

from dele_wbc.actions import (
    ActionChunk,
    ActionSpec,
    ChunkAnchor,
    DeltaMode,
    chunk_from_poses,
    chunk_to_targets,
)


def test_incremental_two_steps_compose():
    anchor = ChunkAnchor(ee_poses=np.stack([pose(rx(0.2), (0.3, 0.2, 1.0)), pose()]), base_pose=np.eye(4))
    a = raw(2)
    a[0, :6] = [0.01, 0.0, -0.02, 0.1, 0.0, 0.0]
    a[1, :6] = [0.0, 0.03, 0.0, 0.0, 0.0, 0.4]
    targets = ActionChunk.from_array(a).to_targets(anchor)
    R0 = rx(0.2)
    assert_pose_close(targets[0, 0, :3, :3], rx(0.1) @ R0)
    assert_pose_close(targets[1, 0, :3, :3], rz(0.4) @ rx(0.1) @ R0)
    assert_pose_close(targets[1, 0, :3, 3], [0.31, 0.23, 0.98])
    # The right arm did not move.
    assert_pose_close(targets[:, 1], np.stack([np.eye(4)] * 2))


@pytest.mark.parametrize("mode", [DeltaMode.INCREMENTAL, DeltaMode.CHUNK_RELATIVE])
def test_translation_in_base_frame_with_yawed_base(mode):
    base = pose(rz(math.pi / 2), (1.0, 2.0, 0.0))
    ee_world = pose(rx(0.3), (1.5, 2.4, 0.9))
    anchor = ChunkAnchor(ee_poses=np.stack([ee_world, ee_world]), base_pose=base)
    a = raw(1)
    a[0, col("left", "dx")] = 0.01
    a[0, col("right", "droll")] = 0.2
    targets = ActionChunk.from_array(a, ActionSpec(delta_mode=mode)).to_targets(anchor)
    # Base x is world +y.
    assert_pose_close(targets[0, 0, :3, 3], ee_world[:3, 3] + [0, 0.01, 0])
    assert_pose_close(targets[0, 0, :3, :3], ee_world[:3, :3])
    # A base-frame roll is a rotation about world +y, applied on the left.
    assert_pose_close(targets[0, 1, :3, :3], ry(0.2) @ ee_world[:3, :3])
    assert_pose_close(targets[0, 1, :3, 3], ee_world[:3, 3])


def test_ee_frame_uses_the_ee_axes():
    ee = pose(ry(-math.pi / 2), (0.5, 0.0, 1.0))  # EE x axis points along world +z
    assert_pose_close(ee[:3, 0], [0, 0, 1])
    anchor = ChunkAnchor(ee_poses=np.stack([ee, ee]), base_pose=pose(rz(0.7), (0.2, 0.1, 0)))
    a = raw(2)
    a[0, col("left", "dx")] = 0.01
    a[1, col("left", "dx")] = 0.01
    a[0, col("right", "droll")] = 0.3
    a[1, col("right", "dz")] = 0.02
    ee_spec = ActionSpec(delta_mode=DeltaMode.EE_FRAME)
    targets = ActionChunk.from_array(a, ee_spec).to_targets(anchor)
    assert_pose_close(targets[1, 0, :3, 3], [0.5, 0.0, 1.02])
    R1 = ee[:3, :3] @ rx(0.3)  # rotation about the EE's own x axis, on the right
    assert_pose_close(targets[0, 1, :3, :3], R1)
    # Step 1 translates along the *rotated* EE z axis.
    assert_pose_close(targets[1, 1, :3, 3], ee[:3, 3] + 0.02 * R1[:, 2])
    # The base pose plays no part in EE-frame mode.
    other = ChunkAnchor(ee_poses=anchor.ee_poses, base_pose=pose(rz(-2.0), (3, -1, 0.2)))
    np.testing.assert_allclose(ActionChunk.from_array(a, ee_spec).to_targets(other), targets, atol=1e-12)
    # Contrast: incremental mode with an unyawed base moves along world x.
    flat = ChunkAnchor(ee_poses=anchor.ee_poses, base_pose=np.eye(4))
    inc = ActionChunk.from_array(a).to_targets(flat)
    assert_pose_close(inc[1, 0, :3, 3], [0.52, 0.0, 1.0])


def test_chunk_relative_steps_are_independent():
    anchor = random_anchor(np.random.default_rng(4))
    spec = ActionSpec(delta_mode=DeltaMode.CHUNK_RELATIVE)
    a = raw(3)
    a[:, col("left", "dy")] = [0.03, 0.06, 0.03]
    a[:, col("left", "dpitch")] = [0.2, 0.4, 0.2]
    targets = ActionChunk.from_array(a, spec).to_targets(anchor)
    np.testing.assert_allclose(targets[0], targets[2], atol=1e-12)
    base_R = anchor.base_pose[:3, :3]
    expected_p = anchor.ee_poses[0, :3, 3] + base_R @ [0, 0.06, 0]
    np.testing.assert_allclose(targets[1, 0, :3, 3], expected_p, atol=1e-12)
    expected_R = base_R @ ry(0.4) @ base_R.T @ anchor.ee_poses[0, :3, :3]
    np.testing.assert_allclose(targets[1, 0, :3, :3], expected_R, atol=1e-12)


def reference_targets(deltas: np.ndarray, mode: DeltaMode, anchor: ChunkAnchor) -> np.ndarray:
    """World-frame recursion written with scipy, step by step (independent oracle)."""
    Rb, pb = anchor.base_pose[:3, :3], anchor.base_pose[:3, 3]
    out = np.zeros((len(deltas), 2, 4, 4))
    for arm in range(2):
        R0, p0 = anchor.ee_poses[arm, :3, :3], anchor.ee_poses[arm, :3, 3]
        R, p = R0, p0
        for k, d in enumerate(deltas[:, arm]):
            dR = Rotation.from_euler("xyz", d[3:]).as_matrix()
            if mode is DeltaMode.INCREMENTAL:
                R, p = Rb @ dR @ Rb.T @ R, p + Rb @ d[:3]
            elif mode is DeltaMode.CHUNK_RELATIVE:
                R, p = Rb @ dR @ Rb.T @ R0, p0 + Rb @ d[:3]
            else:
                R, p = R @ dR, p + R @ d[:3]
            out[k, arm] = pose(R, p)
    assert pb.shape == (3,)
    return out


@pytest.mark.parametrize("mode", MODES)
def test_targets_match_reference_and_round_trip(mode):
    rng = np.random.default_rng(5)
    spec = ActionSpec(delta_mode=mode)
    for _ in range(10):
        anchor = random_anchor(rng)
        chunk = ActionChunk(random_deltas(rng, 60, spec), rng.integers(0, 2, (60, 2)), spec)
        targets = chunk_to_targets(chunk, anchor)
        np.testing.assert_allclose(targets, reference_targets(chunk.deltas, mode, anchor), atol=1e-12)
        # chunk -> targets -> chunk
        poses = np.concatenate([anchor.ee_poses[None], targets])
        back = chunk_from_poses(poses, anchor.base_pose, chunk.gripper, spec)
        np.testing.assert_allclose(back.deltas, chunk.deltas, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(back.gripper, chunk.gripper)
        assert back.spec is spec
