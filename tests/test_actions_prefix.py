"""``ChunkPrefix``: the steps that still run while the next chunk is computed."""

import numpy as np
import pytest

from dele_wbc.actions import ACTION_DIM, ChunkPrefix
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
