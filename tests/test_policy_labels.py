"""Tests of dele.labels: frame t's label chunk reproduces the next H commanded targets; padding past the end."""

from __future__ import annotations

import numpy as np
import pytest
from dele.errors import DatasetError
from dele.labels import base_poses, chunk_labels, label_targets
from scipy.spatial.transform import Rotation

from dele_wbc.actions import ActionSpec, DeltaMode
from dele_wbc.controller import chassis_pose


def _poses(n: int, rng: np.random.Generator, step: float = 0.01) -> np.ndarray:
    """(n, 2, 4, 4) smooth random world poses (a random walk of small steps)."""
    T = np.zeros((n, 2, 4, 4))
    T[..., 3, 3] = 1.0
    p = np.cumsum(rng.normal(scale=step, size=(n, 2, 3)), axis=0) + [0.5, 0.0, 1.0]
    rv = np.cumsum(rng.normal(scale=step, size=(n, 2, 3)), axis=0)
    T[..., :3, 3] = p
    T[..., :3, :3] = Rotation.from_rotvec(rv.reshape(-1, 3)).as_matrix().reshape(n, 2, 3, 3)
    return T


def _episode(n: int = 25, seed: int = 0):
    rng = np.random.default_rng(seed)
    q = np.zeros((n, 23))
    q[:, :3] = np.cumsum(rng.normal(scale=0.01, size=(n, 3)), axis=0)
    targets = _poses(n, rng)
    ee = targets + np.pad(rng.normal(scale=1e-3, size=(n, 2, 3, 1)), ((0, 0), (0, 0), (0, 1), (3, 0)))
    bits = (np.arange(n)[:, None] >= [8, 15]).astype(int)
    return ee, base_poses(q), targets, bits, q


@pytest.mark.parametrize("mode", list(DeltaMode))
def test_label_turned_back_into_targets_reproduces_the_next_commands(mode):
    ee, base, targets, bits, _ = _episode()
    h = 10
    labels = chunk_labels(ee, base, targets, bits, horizon=h, spec=ActionSpec(delta_mode=mode))
    n = len(ee)
    assert labels.actions.shape == (n, h, 14) and labels.is_pad.shape == (n, h)
    for t in range(n):
        back = label_targets(labels.actions[t], ee[t], base[t], ActionSpec(delta_mode=mode))
        valid = ~labels.is_pad[t]
        np.testing.assert_allclose(back[valid], targets[t : t + valid.sum()], atol=1e-9, rtol=0)
        assert np.array_equal(labels.actions[t, valid][:, [6, 13]], bits[t : t + valid.sum()])
        # padded steps hold the last target and the last bits
        if (~valid).any():
            np.testing.assert_allclose(back[~valid], np.broadcast_to(targets[-1], back[~valid].shape), atol=1e-9)
            assert np.all(labels.actions[t, ~valid][:, [6, 13]] == bits[-1])


def test_padding_flags_and_exact_zero_deltas():
    ee, base, targets, bits, _ = _episode(n=12)
    labels = chunk_labels(ee, base, targets, bits, horizon=5)
    assert not labels.is_pad[:8].any()
    assert labels.is_pad[8].tolist() == [False] * 4 + [True]
    assert labels.is_pad[11].tolist() == [False] + [True] * 4
    pose = [c for c in range(14) if c % 7 != 6]
    assert np.all(labels.actions[11, 1:][:, pose] == 0.0), "a held target is an exact zero incremental delta"
    rel = chunk_labels(ee, base, targets, bits, horizon=5, spec=ActionSpec(delta_mode="chunk_relative"))
    assert np.all(rel.actions[11, 1:][:, pose] == rel.actions[11, 0][pose]), "chunk-relative repeats the offset"


def test_base_poses_are_the_chassis_frames():
    _, _, _, _, q = _episode(n=4)
    for row, B in zip(q, base_poses(q), strict=True):
        assert np.array_equal(B, chassis_pose(row[:3]))


def test_bad_inputs_raise_dataset_errors():
    ee, base, targets, bits, _ = _episode(n=6)
    with pytest.raises(DatasetError, match="targets has shape"):
        chunk_labels(ee, base, targets[:-1], bits)
    with pytest.raises(DatasetError, match="0 or 1"):
        chunk_labels(ee, base, targets, bits + 0.5)
    with pytest.raises(DatasetError, match="horizon"):
        chunk_labels(ee, base, targets, bits, horizon=0)
    bad = ee.copy()
    bad[3, 0, :3, :3] *= 2.0
    with pytest.raises(DatasetError, match="frame 3"):
        chunk_labels(bad, base, targets, bits)
    with pytest.raises(DatasetError, match="non-finite"):
        chunk_labels(ee, base, np.full_like(targets, np.nan), bits)


def test_bound_violations_are_counted_per_frame():
    ee, base, targets, bits, _ = _episode(n=12)
    jumped = targets.copy()
    jumped[6:, 0, 0, 3] += 0.08  # the left target jumps 8 cm at step 6 (a re-planning join)
    reached = ee.copy()
    reached[7:, 0, 0, 3] += 0.08  # the hand gets there a step later
    labels = chunk_labels(reached, base, jumped, bits, horizon=5)
    assert chunk_labels(ee, base, targets, bits, horizon=5).violations.sum() == 0
    # frames 2..5 hold the jump between two of their steps; frame 6 from its lagging measured pose
    assert np.flatnonzero(labels.violations).tolist() == [2, 3, 4, 5, 6]


def test_masked_steps_and_the_step_after_each_are_left_out_of_every_label():
    ee, base, targets, bits, _ = _episode(n=12)
    masked = np.zeros(12, dtype=bool)
    masked[4:6] = True
    plain = chunk_labels(ee, base, targets, bits, horizon=5)
    labels = chunk_labels(ee, base, targets, bits, horizon=5, masked=masked)
    np.testing.assert_array_equal(labels.actions, plain.actions)  # the deltas stay what was commanded
    # frame 2's steps are commands 2..6: 4 and 5 masked, and 6, whose incremental delta starts at 5
    assert labels.is_pad[2].tolist() == [False, False, True, True, True]
    assert labels.is_pad[4].tolist() == [True, True, True, False, False]
    assert labels.is_pad[6].tolist() == [False] * 5, "a label starting after the masked run is whole"
    assert not labels.is_pad[:0].any() and labels.is_pad[0].tolist() == [False] * 4 + [True]
    with pytest.raises(DatasetError, match="masked"):
        chunk_labels(ee, base, targets, bits, masked=masked[:-1])


def test_no_label_runs_past_the_first_cut_after_its_frame():
    ee, base, targets, bits, _ = _episode(n=20)
    h = 8
    labels = chunk_labels(ee, base, targets, bits, horizon=h, cuts=[4, 8])
    plain = chunk_labels(ee, base, targets, bits, horizon=h)
    after = list(range(8, 20))
    assert np.array_equal(labels.actions[after], plain.actions[after]), "frames after the last cut keep their labels"
    pose = [c for c in range(14) if c % 7 != 6]
    for t in range(8):
        end = 4 if t < 4 else 8  # the first cut after t
        valid = ~labels.is_pad[t]
        assert valid.tolist() == [t + j < end for j in range(h)], "steps past the cut are padded"
        back = label_targets(labels.actions[t], ee[t], base[t])
        np.testing.assert_allclose(back[valid], targets[t:end], atol=1e-9, rtol=0)
        np.testing.assert_allclose(back[~valid], np.broadcast_to(targets[end - 1], back[~valid].shape), atol=1e-9)
        assert np.array_equal(labels.actions[t, valid][:, [6, 13]], bits[t:end])
        assert np.all(labels.actions[t, ~valid][:, pose] == 0.0), "a held step's delta is exactly zero"


@pytest.mark.parametrize("cut", [0, 21, -3, 2.5, True])
def test_a_cut_outside_the_episode_is_refused(cut):
    ee, base, targets, bits, _ = _episode(n=20)
    with pytest.raises(DatasetError, match=r"is not a frame in 1 \.\. 20"):
        chunk_labels(ee, base, targets, bits, horizon=8, cuts=[cut])
