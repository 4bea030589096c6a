"""``ChunkPrefix``: the steps that still run while the next chunk is computed."""

import numpy as np
import pytest

from dele_wbc.actions import ACTION_DIM, ActionChunk, ActionSpec, ChunkPrefix, DeltaMode
from dele_wbc.errors import ActionError


def test_a_prefix_keeps_its_rows_read_only():
    rows = np.arange(3 * ACTION_DIM, dtype=float).reshape(3, ACTION_DIM)
    prefix = ChunkPrefix(rows, 2)
    assert prefix.delay == 2 and prefix.actions.shape == (3, ACTION_DIM)
    np.testing.assert_array_equal(prefix.actions, rows)
    with pytest.raises(ValueError):
        prefix.actions[0, 0] = 1.0


def test_the_empty_prefix_is_the_synchronous_case():
    prefix = ChunkPrefix.empty()
    assert prefix.actions.shape == (0, ACTION_DIM) and prefix.delay == 0


@pytest.mark.parametrize(
    ("actions", "delay", "names"),
    [
        (np.zeros((3, 13)), 0, "shape"),
        (np.zeros((3, ACTION_DIM)), 4, "delay"),
        (np.zeros((3, ACTION_DIM)), -1, "delay"),
        (np.zeros((3, ACTION_DIM)), 1.0, "int"),
        (np.zeros((3, ACTION_DIM)), True, "int"),
        (np.full((3, ACTION_DIM), np.nan), 0, "non-finite"),
        (np.array([["a"] * ACTION_DIM]), 0, "dtype"),
    ],
)
def test_a_bad_prefix_is_an_action_error_that_names_it(actions, delay, names):
    with pytest.raises(ActionError, match=names):
        ChunkPrefix(actions, delay)


def test_splice_writes_the_delay_rows_limited_to_the_bounds():
    spec = ActionSpec()
    rows = np.zeros((5, ACTION_DIM))
    rows[:, 0] = 2 * spec.max_translation  # a lagging hand's re-anchored rows: past the bound
    rows[:, 6] = 1.0  # the left gripper closes
    chunk = np.zeros((8, ACTION_DIM))
    chunk[:, [0, 7]] = 1e-3
    out = ChunkPrefix(rows, delay=3).splice(chunk, spec)
    assert out is not chunk and np.array_equal(chunk[:3, [0, 7]], np.full((3, 2), 1e-3))  # a copy
    assert np.array_equal(out[:3, 0], [spec.max_translation] * 3) and np.array_equal(out[:3, 6], [1.0] * 3)
    assert np.array_equal(out[:3, 1:6], np.zeros((3, 5))) and np.array_equal(out[3:], chunk[3:])
    assert ActionChunk.from_array(out, spec).deltas.shape[0] == 8  # strict-valid: not refused for the prefix


def test_splice_rate_limits_chunk_relative_rows_and_leaves_other_shapes_alone():
    spec = ActionSpec(delta_mode=DeltaMode.CHUNK_RELATIVE)
    rows = np.zeros((4, ACTION_DIM))
    rows[:, 2] = np.arange(1, 5) * 2 * spec.max_translation  # offsets that grow twice as fast as allowed
    out = ChunkPrefix(rows, delay=4).splice(np.zeros((6, ACTION_DIM)), spec)
    assert np.allclose(out[:4, 2], np.arange(1, 5) * spec.max_translation, rtol=0, atol=8 * np.finfo(float).eps)
    odd = np.zeros((6, 3))
    assert np.array_equal(ChunkPrefix(rows, delay=4).splice(odd, spec), odd)
    assert ChunkPrefix(rows, delay=4).splice(np.zeros((2, ACTION_DIM)), spec).shape == (2, ACTION_DIM)
