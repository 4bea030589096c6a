"""Tests of dele_wbc.actions.layout: the action layout (where each of a step's 14 numbers lives)."""

from __future__ import annotations

from actions_helpers import raw

from dele_wbc.actions import (
    ACTION_DIM,
    ARM_DIM,
    ARM_SLICES,
    ARMS,
    COMPONENTS,
    GRIPPER,
    ROTATION,
    TRANSLATION,
    ActionChunk,
)


def test_layout_constants():
    assert ACTION_DIM == 14 and ARM_DIM == 7 and ARMS == ("left", "right")
    assert TRANSLATION == slice(0, 3) and ROTATION == slice(3, 6) and GRIPPER == 6
    assert COMPONENTS == ("dx", "dy", "dz", "droll", "dpitch", "dyaw", "gripper")
    assert ARM_SLICES == (slice(0, 7), slice(7, 14))
    # The layout the policy sees: index 7 + 4 is the right arm's dpitch.
    a = raw(1)
    a[0, 11] = 0.25
    a[0, 6] = 1
    chunk = ActionChunk.from_array(a)
    assert chunk.deltas[0, 1, 4] == 0.25
    assert chunk.gripper.tolist() == [[1, 0]]
