"""The join: the prefix at the new observation, the splice, the re-anchoring per DeltaMode."""

from __future__ import annotations

import numpy as np
import pytest
from actions_helpers import MODES, POSE_TERMS, random_anchor, random_deltas
from float_helpers import float_tol

from dele_wbc.actions import ActionChunk, ActionSpec, ChunkAnchor, ChunkPrefix, DeltaMode, chunk_to_targets
from dele_wbc.actions.layout import ROTATION, TRANSLATION
from dele_wbc.errors import ActionError
from dele_wbc.limits import JointLimits
from dele_wbc.realtime import JoinFigures, prefix_at, reanchor, splice

H = 12


def random_chunk(rng, mode: DeltaMode) -> ActionChunk:
    spec = ActionSpec(delta_mode=mode)
    gripper = rng.integers(0, 2, size=(H, 2))
    return ActionChunk(deltas=random_deltas(rng, H, spec), gripper=gripper, spec=spec)


def moved(anchor: ChunkAnchor, rng) -> ChunkAnchor:
    """The same robot a little later: tools and chassis moved by a few cm and degrees."""
    from scipy.spatial.transform import Rotation

    def nudge(T):
        out = T.copy()
        out[:3, :3] = Rotation.from_rotvec(rng.normal(scale=0.05, size=3)).as_matrix() @ T[:3, :3]
        out[:3, 3] += rng.normal(scale=0.03, size=3)
        return out

    return ChunkAnchor(ee_poses=np.stack([nudge(T) for T in anchor.ee_poses]), base_pose=nudge(anchor.base_pose))


def pose_tol(*arrays) -> float:
    # the targets pass through two recursions and their inverse: three times a pose chain
    return float_tol(*arrays, terms=3 * H * POSE_TERMS)


@pytest.mark.parametrize("mode", MODES)
def test_the_prefix_gives_back_the_unexecuted_targets_from_the_new_observation(mode):
    rng = np.random.default_rng(1)
    chunk, anchor = random_chunk(rng, mode), random_anchor(rng)
    targets = chunk.to_targets(anchor)
    obs = moved(anchor, rng)
    s = 4
    prefix = prefix_at(targets[s:], chunk.gripper[s:], obs, chunk.spec, delay=3)
    assert isinstance(prefix, ChunkPrefix) and prefix.delay == 3 and prefix.actions.shape == (H - s, 14)
    deltas, bits = _rows(prefix)
    back = chunk_to_targets(ActionChunk(deltas=deltas, gripper=bits, spec=chunk.spec), obs)
    np.testing.assert_allclose(back, targets[s:], rtol=0, atol=pose_tol(targets, back))
    np.testing.assert_array_equal(_rows(prefix)[1], chunk.gripper[s:])


def _rows(prefix: ChunkPrefix):
    steps = prefix.actions.reshape(len(prefix.actions), 2, 7)
    return steps[..., :6], steps[..., 6]


def test_an_empty_remainder_is_an_empty_prefix():
    rng = np.random.default_rng(2)
    prefix = prefix_at(np.zeros((0, 2, 4, 4)), np.zeros((0, 2)), random_anchor(rng), ActionSpec(), 0)
    assert prefix.actions.shape == (0, 14) and prefix.delay == 0


@pytest.mark.parametrize("mode", MODES)
def test_reanchoring_keeps_the_targets_and_starts_from_the_pose_reached(mode):
    rng = np.random.default_rng(3)
    chunk, obs = random_chunk(rng, mode), random_anchor(rng)
    d = 3
    targets = chunk.to_targets(obs)[d:]
    switch = moved(obs, rng)
    again = reanchor(targets, chunk.gripper[d:], switch, chunk.spec)
    assert again.horizon == H - d and again.spec.delta_mode is mode
    back = again.to_targets(switch)
    np.testing.assert_allclose(back, targets, rtol=0, atol=pose_tol(targets, back))
    # row 0 goes from the pose reached to the target of row d, in the mode's own terms
    local_s = np.linalg.inv(switch.base_pose) @ switch.ee_poses
    local_d = np.linalg.inv(switch.base_pose) @ targets[0]
    p_s, R_s, p_d = local_s[:, :3, 3], local_s[:, :3, :3], local_d[:, :3, 3]
    dp0 = again.deltas[0][..., TRANSLATION]
    if mode is DeltaMode.EE_FRAME:
        expected = np.einsum("aji,aj->ai", R_s, p_d - p_s)
    else:
        expected = p_d - p_s
    np.testing.assert_allclose(dp0, expected, rtol=0, atol=pose_tol(local_s, local_d))


@pytest.mark.parametrize("mode", [DeltaMode.INCREMENTAL, DeltaMode.EE_FRAME])
def test_in_a_stepwise_mode_the_later_rows_keep_their_steps_when_the_chassis_stays(mode):
    rng = np.random.default_rng(4)
    chunk, obs = random_chunk(rng, mode), random_anchor(rng)
    d = 2
    switch = ChunkAnchor(ee_poses=moved(obs, rng).ee_poses, base_pose=obs.base_pose)
    targets = chunk.to_targets(obs)
    again = reanchor(targets[d:], chunk.gripper[d:], switch, chunk.spec)
    np.testing.assert_allclose(again.deltas[1:], chunk.deltas[d + 1 :], rtol=0, atol=pose_tol(targets))


def test_in_chunk_relative_mode_every_row_becomes_an_offset_from_the_pose_reached():
    rng = np.random.default_rng(5)
    chunk, obs = random_chunk(rng, DeltaMode.CHUNK_RELATIVE), random_anchor(rng)
    d = 2
    switch = ChunkAnchor(ee_poses=moved(obs, rng).ee_poses, base_pose=obs.base_pose)
    again = reanchor(chunk.to_targets(obs)[d:], chunk.gripper[d:], switch, chunk.spec)
    local_o = np.linalg.inv(obs.base_pose) @ obs.ee_poses
    local_s = np.linalg.inv(obs.base_pose) @ switch.ee_poses
    shift = local_o[:, :3, 3] - local_s[:, :3, 3]
    expected = chunk.deltas[d:][..., TRANSLATION] + shift
    np.testing.assert_allclose(again.deltas[..., TRANSLATION], expected, rtol=0, atol=pose_tol(local_o, local_s))
    assert not np.allclose(again.deltas[..., ROTATION], chunk.deltas[d:][..., ROTATION])


def test_a_splice_puts_the_prefix_rows_first_and_keeps_the_rest():
    rng = np.random.default_rng(6)
    chunk = random_chunk(rng, DeltaMode.INCREMENTAL)
    rows = np.zeros((5, 14))
    rows[:, 0] = 0.001
    rows[:, 6] = 1.0
    spliced = splice(chunk, ChunkPrefix(rows, 3))
    np.testing.assert_array_equal(spliced.to_array()[:3], rows[:3])
    np.testing.assert_array_equal(spliced.to_array()[3:], chunk.to_array()[3:])
    assert splice(chunk, ChunkPrefix(rows, 0)) is chunk
    with pytest.raises(ActionError, match="cannot follow a delay of 5"):
        splice(ActionChunk.hold(5), ChunkPrefix(rows, 5))


def test_reanchor_needs_targets():
    with pytest.raises(ActionError, match="m >= 1"):
        reanchor(np.zeros((0, 2, 4, 4)), np.zeros((0, 2)), random_anchor(np.random.default_rng(0)), ActionSpec())


def test_join_figures_are_the_largest_jumps_against_the_limits():
    limits = JointLimits(
        names=("a", "b"),
        lower=np.array([-1.0, -1.0]),
        upper=np.array([1.0, 1.0]),
        velocity=np.array([2.0, 1.0]),
        acceleration=np.array([10.0, 4.0]),
    )
    old = (np.array([0.0, 0.1]), np.array([1.0, 0.5]), np.array([0.0, 0.0]))
    new = (np.array([0.0, 0.4]), np.array([0.0, 0.5]), np.array([5.0, 2.0]))
    join = JoinFigures.between(old, new, limits)
    assert join.position_jump == pytest.approx(0.3)
    assert join.velocity_jump == 1.0 and join.velocity_ratio == 0.5
    assert join.acceleration_ratio == 0.5
