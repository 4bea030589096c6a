"""Tests of dele_wbc.actions.bounds: reject and clip at the per-step bounds.

In chunk-relative mode the bounds apply to the step-to-step change, and clipping
rate-limits the offsets.
"""

from __future__ import annotations

import numpy as np
import pytest
from actions_helpers import assert_message, col, random_anchor, random_deltas, raw

from dele_wbc.actions import (
    ActionChunk,
    ActionSpec,
    DeltaMode,
    chunk_from_poses,
)
from dele_wbc.errors import ActionError


def test_translation_out_of_bounds():
    a = raw(4)
    a[1, col("left", "dz")] = 0.06
    with pytest.raises(ActionError) as exc:
        ActionChunk.from_array(a)
    assert_message(exc, "step 1", "left arm", "dz = 0.06", "bound 0.05 m")


def test_rotation_out_of_bounds_example_message():
    a = raw(5)
    a[3, col("right", "dpitch")] = 0.73
    with pytest.raises(ActionError) as exc:
        ActionChunk.from_array(a)
    assert str(exc.value) == "step 3, right arm, dpitch = 0.73 exceeds the bound 0.5 rad"


def test_first_violation_named_and_others_counted():
    a = raw(4)
    a[2, col("left", "dyaw")] = -0.6
    a[3, col("right", "dx")] = 0.2
    with pytest.raises(ActionError) as exc:
        ActionChunk.from_array(a)
    assert_message(exc, "step 2", "left arm", "dyaw = -0.6", "(and 1 more)")


def test_values_at_the_bound_are_accepted():
    a = raw(2)
    a[0, col("left", "dx")] = -0.05
    a[1, col("right", "droll")] = 0.5
    chunk = ActionChunk.from_array(a)
    assert chunk.deltas[0, 0, 0] == -0.05 and chunk.deltas[1, 1, 3] == 0.5


def test_clip_mode_clips_to_bound_and_reports():
    spec = ActionSpec(on_violation="clip")
    a = raw(5)
    a[1, col("left", "dz")] = 0.2
    a[3, col("right", "dpitch")] = -0.73
    a[4, col("right", "dx")] = 0.03  # within bounds: untouched
    chunk = ActionChunk.from_array(a, spec)
    assert chunk.deltas[1, 0, 2] == 0.05
    assert chunk.deltas[3, 1, 4] == -0.5
    assert chunk.deltas[4, 1, 0] == 0.03
    assert chunk.clipped == (
        "step 1, left arm, dz = 0.2 clipped to 0.05 m",
        "step 3, right arm, dpitch = -0.73 clipped to -0.5 rad",
    )
    assert chunk.violations() == ()


def test_clip_mode_ee_frame_clips_components():
    spec = ActionSpec(on_violation="clip", delta_mode=DeltaMode.EE_FRAME, max_rotation=0.1)
    a = raw(1)
    a[0, col("left", "dyaw")] = 0.3
    chunk = ActionChunk.from_array(a, spec)
    assert chunk.deltas[0, 0, 5] == pytest.approx(0.1)
    assert len(chunk.clipped) == 1 and "dyaw" in chunk.clipped[0]


def test_chunk_relative_bounds_apply_to_changes():
    spec = ActionSpec(delta_mode=DeltaMode.CHUNK_RELATIVE)
    ramp = raw(3)
    ramp[:, col("left", "dx")] = [0.04, 0.08, 0.12]  # offsets above 0.05, changes 0.04
    ramp[:, col("right", "dyaw")] = [0.4, 0.8, 1.2]
    chunk = ActionChunk.from_array(ramp, spec)
    np.testing.assert_allclose(chunk.deltas[:, 0, 0], [0.04, 0.08, 0.12])
    # The same offsets are far out of bounds read as incremental deltas.
    with pytest.raises(ActionError):
        ActionChunk.from_array(ramp)
    jump = raw(3)
    jump[1, col("right", "dy")] = 0.08  # 0 -> 0.08 -> 0: two violations
    with pytest.raises(ActionError) as exc:
        ActionChunk.from_array(jump, spec)
    assert_message(
        exc,
        "step 1",
        "right arm",
        "dy",
        "changes by 0.08",
        "since step 0",
        "bound 0.05 m",
        "(and 1 more)",
    )
    first = raw(1)
    first[0, col("left", "droll")] = 0.6
    with pytest.raises(ActionError) as exc:
        ActionChunk.from_array(first, spec)
    assert_message(exc, "step 0", "left arm", "droll", "since the chunk start", "0.6")


def test_chunk_relative_matches_incremental_speed_bound():
    """A motion accepted in one mode is accepted in the other (same physical bound)."""
    rng = np.random.default_rng(2)
    anchor = random_anchor(rng)
    inc_spec = ActionSpec()
    inc = ActionChunk(random_deltas(rng, 20, inc_spec), np.zeros((20, 2)), inc_spec)
    poses = np.concatenate([anchor.ee_poses[None], inc.to_targets(anchor)])
    rel = chunk_from_poses(poses, anchor.base_pose, np.zeros((20, 2)), ActionSpec(delta_mode=DeltaMode.CHUNK_RELATIVE))
    assert rel.violations() == ()
    ActionChunk.from_array(rel.to_array(), rel.spec)  # does not raise


def test_chunk_relative_clip_rate_limits_toward_offsets():
    spec = ActionSpec(delta_mode=DeltaMode.CHUNK_RELATIVE, on_violation="clip")
    a = raw(4)
    a[:, col("left", "dx")] = 0.12
    a[:, col("right", "dyaw")] = 1.2
    chunk = ActionChunk.from_array(a, spec)
    np.testing.assert_allclose(chunk.deltas[:, 0, 0], [0.05, 0.10, 0.12, 0.12], atol=1e-15)
    np.testing.assert_allclose(chunk.deltas[:, 1, 5], [0.5, 1.0, 1.2, 1.2], atol=1e-12)
    assert chunk.clipped[0] == "step 0, left arm, dx change 0.12 clipped to 0.05 m"
    assert len(chunk.clipped) == 4  # steps 0 and 1, both arms
    assert chunk.violations() == ()


def test_chunk_relative_clip_reports_the_step_change_after_the_first_step():
    """At step k > 0 the bound applies to the change since the previous (clipped) offset, and the
    report names that change and its clipped value, not the offset (they coincide at step 0 only)."""
    spec = ActionSpec(delta_mode=DeltaMode.CHUNK_RELATIVE, on_violation="clip")
    a = raw(2)
    a[:, col("left", "dx")] = [0.04, 0.12]  # changes 0.04 (within 0.05), then 0.08
    chunk = ActionChunk.from_array(a, spec)
    np.testing.assert_allclose(chunk.deltas[:, 0, 0], [0.04, 0.09], atol=1e-15)
    assert chunk.clipped == ("step 1, left arm, dx change 0.08 clipped to 0.05 m",)
    assert chunk.violations() == ()
