"""Tests of dele_wbc.actions.chunk: ActionChunk's checks and accepted inputs.

Malformed input raises ActionError naming step, arm and component (and nothing
else, hypothesis-checked); ints, lists and single steps are accepted; the
gripper rule, the constructor's checks and ``hold``.
"""

from __future__ import annotations

import hypothesis.extra.numpy as hnp
import numpy as np
import pytest
from actions_helpers import HYPO, MODES, assert_message, col, random_anchor, raw
from hypothesis import given
from hypothesis import strategies as st

from dele_wbc.actions import (
    ACTION_DIM,
    ARM_SLICES,
    COMPONENTS,
    GRIPPER,
    ROTATION,
    TRANSLATION,
    ActionChunk,
    ActionSpec,
    DeltaMode,
    chunk_or_raw,
)
from dele_wbc.errors import ActionError, DeleWbcError


def test_action_error_family():
    assert issubclass(ActionError, ValueError) and issubclass(ActionError, DeleWbcError)


@pytest.mark.parametrize(
    "a, parts",
    [
        (np.zeros(()), ["shape ()"]),
        (np.zeros((2, 3, 14)), ["shape (2, 3, 14)"]),
        (np.zeros((4, 13)), ["shape (4, 13)", "14"]),
        (np.zeros((4, 15)), ["shape (4, 15)"]),
        (np.zeros(13), ["shape (13,)"]),
        (np.zeros((0, 14)), ["empty", "H = 0"]),
        (np.zeros((4, 14), dtype=object), ["dtype object"]),
        (np.zeros((4, 14), dtype=complex), ["dtype complex128"]),
        (np.zeros((4, 14), dtype=bool), ["dtype bool"]),
        (np.full((4, 14), "0"), ["dtype <U1"]),
        ([[0.0] * 14, [0.0] * 13], ["cannot be read as a numeric array"]),
        (None, ["dtype object"]),
        ("zeros", ["dtype <U5"]),
    ],
)
def test_malformed_shape_and_dtype(a, parts):
    with pytest.raises(ActionError) as exc:
        ActionChunk.from_array(a)
    assert_message(exc, *parts)


def test_horizon_above_max_horizon():
    with pytest.raises(ActionError) as exc:
        ActionChunk.from_array(raw(11), ActionSpec(max_horizon=10))
    assert_message(exc, "H = 11", "max_horizon 10")
    assert ActionChunk.from_array(raw(10), ActionSpec(max_horizon=10)).horizon == 10


@pytest.mark.parametrize("value, text", [(float("nan"), "NaN"), (float("inf"), "+inf"), (-float("inf"), "-inf")])
def test_non_finite_names_step_arm_component(value, text):
    a = raw(5)
    a[2, col("right", "dy")] = value
    with pytest.raises(ActionError) as exc:
        ActionChunk.from_array(a)
    assert_message(exc, "step 2", "right arm", "dy", text)


def test_non_finite_gripper_is_named():
    a = raw(3)
    a[1, col("left", "gripper")] = np.nan
    with pytest.raises(ActionError) as exc:
        ActionChunk.from_array(a, ActionSpec(strict_gripper=False))
    assert_message(exc, "step 1", "left arm", "gripper", "NaN")


def test_non_finite_reported_even_in_clip_mode():
    a = raw(2)
    a[0, col("left", "dz")] = np.inf
    with pytest.raises(ActionError, match="dz"):
        ActionChunk.from_array(a, ActionSpec(on_violation="clip"))


@pytest.mark.parametrize("on_violation", ["reject", "clip"])
@pytest.mark.parametrize("mode", list(DeltaMode))
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("column", range(14))
def test_every_non_finite_component_raises_in_every_mode(column, value, mode, on_violation):
    """A non-finite value in any of the 14 components (rotations and gripper bits included)
    raises, also where clipping would otherwise repair an out-of-range value."""
    a = raw(3)
    a[2, column] = value
    spec = ActionSpec(on_violation=on_violation, delta_mode=mode, strict_gripper=column % 7 != 6)
    with pytest.raises(ActionError) as exc:
        ActionChunk.from_array(a, spec)
    arm, comp = ("left", "right")[column // 7], COMPONENTS[column % 7]
    assert_message(exc, "step 2", f"{arm} arm", comp)


@pytest.mark.parametrize("value", [0.5, 2.0, -1.0])
def test_strict_gripper_rejects_non_bits(value):
    a = raw(3)
    a[2, col("right", "gripper")] = value
    with pytest.raises(ActionError) as exc:
        ActionChunk.from_array(a)
    assert_message(exc, "step 2", "right arm", "gripper", f"{value:g}", "not 0 or 1")


def test_non_actionspec_spec_is_action_error():
    with pytest.raises(ActionError, match="ActionSpec"):
        ActionChunk.from_array(raw(), spec={"max_translation": 1.0})


def test_single_step_and_ints_and_lists():
    one = ActionChunk.from_array(np.zeros(14))
    assert one.horizon == 1 and one.deltas.shape == (1, 2, 6) and one.gripper.shape == (1, 2)
    ints = np.zeros((3, 14), dtype=np.int32)
    ints[:, col("right", "gripper")] = 1
    chunk = ActionChunk.from_array(ints)
    assert chunk.deltas.dtype == np.float64 and chunk.gripper.dtype == np.int8
    assert chunk.gripper.tolist() == [[0, 1]] * 3
    listed = ActionChunk.from_array([[0.01] * 6 + [1] + [0.0] * 7])
    assert listed.deltas[0, 0].tolist() == [0.01] * 6


def test_to_array_round_trip_and_copy():
    rng = np.random.default_rng(1)
    a = raw(6)
    for arm in range(2):
        s = ARM_SLICES[arm]
        a[:, s][:, TRANSLATION] = rng.uniform(-0.05, 0.05, (6, 3))
        a[:, s][:, ROTATION] = rng.uniform(-0.5, 0.5, (6, 3))
        a[:, s.start + GRIPPER] = rng.integers(0, 2, 6)
    chunk = ActionChunk.from_array(a)
    out = chunk.to_array()
    assert out.shape == (6, 14) and out.dtype == np.float64
    np.testing.assert_array_equal(out, a)
    a[0, 0] = 0.04  # the chunk owns a copy
    assert chunk.deltas[0, 0, 0] != 0.04
    with pytest.raises(ValueError):
        chunk.deltas[0, 0, 0] = 1.0  # read-only
    assert chunk.clipped == ()


def test_constructor_validates_structure():
    with pytest.raises(ActionError, match=r"\(H, 2, 6\)"):
        ActionChunk(deltas=np.zeros((3, 2, 7)), gripper=np.zeros((3, 2)), spec=ActionSpec())
    with pytest.raises(ActionError, match="gripper"):
        ActionChunk(deltas=np.zeros((3, 2, 6)), gripper=np.zeros((2, 2)), spec=ActionSpec())
    with pytest.raises(ActionError, match="not 0 or 1"):
        ActionChunk(deltas=np.zeros((1, 2, 6)), gripper=[[0.5, 0]], spec=ActionSpec())
    with pytest.raises(ActionError, match="step 0, left arm, droll is NaN"):
        d = np.zeros((1, 2, 6))
        d[0, 0, 3] = np.nan
        ActionChunk(deltas=d, gripper=[[0, 0]], spec=ActionSpec())
    with pytest.raises(ActionError, match="ActionSpec"):
        ActionChunk(deltas=np.zeros((1, 2, 6)), gripper=[[0, 0]], spec=None)


def test_non_strict_gripper_thresholds_at_half():
    spec = ActionSpec(strict_gripper=False)
    values = [0.0, 0.49, 0.5, 0.51, 1.0, -3.0, 7.0]
    a = raw(len(values))
    a[:, col("left", "gripper")] = values
    a[:, col("right", "gripper")] = 1 - np.array(values)
    chunk = ActionChunk.from_array(a, spec)
    assert chunk.gripper[:, 0].tolist() == [0, 0, 1, 1, 1, 0, 1]
    assert chunk.gripper[:, 1].tolist() == [1, 1, 1, 0, 0, 1, 0]
    custom = ActionChunk.from_array(a, ActionSpec(strict_gripper=False, gripper_threshold=0.8))
    assert custom.gripper[:, 0].tolist() == [0, 0, 0, 0, 1, 0, 1]


@pytest.mark.parametrize("mode", MODES)
def test_zero_chunk_keeps_poses(mode):
    anchor = random_anchor(np.random.default_rng(3))
    chunk = ActionChunk.hold(7, gripper=(1, 0), spec=ActionSpec(delta_mode=mode))
    assert chunk.gripper.tolist() == [[1, 0]] * 7 and not chunk.deltas.any()
    targets = chunk.to_targets(anchor)
    assert targets.shape == (7, 2, 4, 4)
    for k in range(7):
        np.testing.assert_allclose(targets[k], anchor.ee_poses, atol=1e-12)


def test_hold_validation():
    with pytest.raises(ActionError):
        ActionChunk.hold(0)
    with pytest.raises(ActionError):
        ActionChunk.hold(2.0)
    with pytest.raises(ActionError):
        ActionChunk.hold(3, gripper=(0, 2))
    with pytest.raises(ActionError):
        ActionChunk.hold(3, gripper=(0,))
    with pytest.raises(ActionError):
        ActionChunk.hold(1001)


any_dtype = st.one_of(
    hnp.scalar_dtypes(),
    hnp.byte_string_dtypes(),
    hnp.unicode_string_dtypes(),
    hnp.floating_dtypes(sizes=(16, 32, 64)),
)


any_shape = hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=16)


any_array = st.one_of(
    hnp.arrays(dtype=any_dtype, shape=any_shape),
    hnp.arrays(
        dtype=hnp.floating_dtypes(),
        shape=any_shape,
        elements=st.floats(allow_nan=True, allow_infinity=True, width=16),
    ),
    hnp.arrays(
        dtype=object,
        shape=hnp.array_shapes(max_dims=2, max_side=14),
        elements=st.one_of(st.none(), st.floats(), st.text(max_size=3)),
    ),
)


interesting = st.sampled_from(
    [
        0.0,
        1.0,
        -1.0,
        0.5,
        0.01,
        -0.04,
        0.05,
        0.06,
        0.3,
        -0.5,
        0.73,
        1e308,
        -1e-320,
        float("nan"),
        float("inf"),
        -float("inf"),
    ]
)


near_valid = st.one_of(
    hnp.arrays(np.float64, st.tuples(st.integers(0, 8), st.just(ACTION_DIM)), elements=interesting),
    hnp.arrays(np.float64, st.just((ACTION_DIM,)), elements=interesting),
    hnp.arrays(
        st.sampled_from([np.int8, np.uint8, np.int64, np.float32, np.float16]),
        st.tuples(st.integers(0, 5), st.just(ACTION_DIM)),
        elements=st.integers(0, 1),
    ),
)


specs = st.builds(
    ActionSpec,
    on_violation=st.sampled_from(["reject", "clip"]),
    strict_gripper=st.booleans(),
    delta_mode=st.sampled_from(MODES),
    max_horizon=st.integers(1, 10),
)


objects = st.recursive(
    st.one_of(
        st.none(),
        st.booleans(),
        st.integers(),
        st.floats(),
        st.complex_numbers(),
        st.text(max_size=5),
        st.binary(max_size=5),
        st.just(object()),
    ),
    lambda inner: st.one_of(
        st.lists(inner, max_size=15),
        st.tuples(inner, inner),
        st.dictionaries(st.text(max_size=3), inner, max_size=3),
        st.sets(st.integers(), max_size=3),
    ),
    max_leaves=40,
)


ragged = st.lists(st.lists(st.floats(-0.01, 0.01), min_size=13, max_size=15), min_size=1, max_size=4)


def check_accepted(chunk: ActionChunk, spec: ActionSpec) -> None:
    assert isinstance(chunk, ActionChunk)
    assert chunk.deltas.shape == (chunk.horizon, 2, 6) and chunk.deltas.dtype == np.float64
    assert 1 <= chunk.horizon <= spec.max_horizon
    assert np.isfinite(chunk.deltas).all()
    assert set(np.unique(chunk.gripper)) <= {0, 1}
    assert chunk.violations() == ()
    if spec.delta_mode is not DeltaMode.CHUNK_RELATIVE:
        assert (np.abs(chunk.deltas[..., TRANSLATION]) <= spec.max_translation + 1e-12).all()
        assert (np.abs(chunk.deltas[..., ROTATION]) <= spec.max_rotation + 1e-12).all()


@HYPO
@given(a=st.one_of(any_array, near_valid), spec=specs)
def test_any_array_raises_only_action_error(a, spec):
    try:
        chunk = ActionChunk.from_array(a, spec)
    except ActionError as exc:
        assert str(exc)
    else:
        check_accepted(chunk, spec)


@HYPO
@given(a=st.one_of(objects, ragged))
def test_any_object_raises_only_action_error(a):
    try:
        chunk = ActionChunk.from_array(a)
    except ActionError:
        pass
    else:
        check_accepted(chunk, ActionSpec())


@HYPO
@given(spec=st.one_of(objects, st.builds(ActionSpec)))
def test_any_spec_argument_raises_only_action_error(spec):
    try:
        ActionChunk.from_array(raw(2), spec)
    except ActionError:
        assert not isinstance(spec, ActionSpec)


def test_chunk_or_raw_is_the_chunk_or_the_array_the_environment_refuses():
    ok = np.zeros((4, ACTION_DIM))
    assert isinstance(chunk_or_raw(ok), ActionChunk)
    bad = ok.copy()
    bad[1, 0] = np.nan
    assert chunk_or_raw(bad) is bad
    wide = np.full((4, ACTION_DIM), 1.0)  # every delta past its bound
    assert chunk_or_raw(wide, ActionSpec()) is wide
