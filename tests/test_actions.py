"""Tests of dele_wbc.actions: layout, Euler convention, validation, delta math, round trips."""

from __future__ import annotations

import math

import hypothesis.extra.numpy as hnp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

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
    ActionSpec,
    ChunkAnchor,
    DeltaMode,
    chunk_from_poses,
    chunk_to_targets,
    euler_to_matrix,
    matrix_to_euler,
)
from dele_wbc.errors import ActionError, ConfigError, DeleWbcError

MODES = list(DeltaMode)
HYPO = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# -- helpers (independent of the module under test) --


def rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def pose(R=None, p=(0.0, 0.0, 0.0)) -> np.ndarray:
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = p
    return T


def random_anchor(rng: np.random.Generator) -> ChunkAnchor:
    """Random base yaw and position (plus a small tilt) and random EE poses."""
    base_R = (
        rz(rng.uniform(-math.pi, math.pi))
        @ Rotation.from_rotvec(rng.normal(scale=0.05, size=3)).as_matrix()
    )
    base = pose(base_R, rng.uniform(-3, 3, size=3))
    ee = np.stack(
        [
            pose(Rotation.random(random_state=rng).as_matrix(), rng.uniform(-2, 2, size=3))
            for _ in ARMS
        ]
    )
    return ChunkAnchor(ee_poses=ee, base_pose=base)


def random_deltas(rng: np.random.Generator, horizon: int, spec: ActionSpec) -> np.ndarray:
    deltas = np.empty((horizon, 2, 6))
    deltas[..., TRANSLATION] = rng.uniform(
        -spec.max_translation, spec.max_translation, size=(horizon, 2, 3)
    )
    deltas[..., ROTATION] = rng.uniform(-spec.max_rotation, spec.max_rotation, size=(horizon, 2, 3))
    return deltas


def raw(horizon: int = 4) -> np.ndarray:
    """A valid all-zero (H, 14) action array."""
    return np.zeros((horizon, ACTION_DIM))


def col(arm: str, component: str) -> int:
    return ARM_SLICES[ARMS.index(arm)].start + COMPONENTS.index(component)


def assert_message(exc: pytest.ExceptionInfo, *parts: str) -> None:
    message = str(exc.value)
    for part in parts:
        assert part in message, f"{part!r} not in {message!r}"


# -- layout --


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


# -- Euler convention --


def test_roll_maps_y_to_z():
    np.testing.assert_allclose(
        euler_to_matrix([math.pi / 2, 0, 0]) @ [0, 1, 0], [0, 0, 1], atol=1e-15
    )


def test_pitch_maps_z_to_x():
    np.testing.assert_allclose(
        euler_to_matrix([0, math.pi / 2, 0]) @ [0, 0, 1], [1, 0, 0], atol=1e-15
    )


def test_yaw_maps_x_to_y():
    np.testing.assert_allclose(
        euler_to_matrix([0, 0, math.pi / 2]) @ [1, 0, 0], [0, 1, 0], atol=1e-15
    )


def test_composition_order_is_rz_ry_rx():
    r, p, y = 0.3, -0.7, 1.1
    expected = rz(y) @ ry(p) @ rx(r)
    np.testing.assert_allclose(euler_to_matrix([r, p, y]), expected, atol=1e-15)
    assert not np.allclose(euler_to_matrix([r, p, y]), rx(r) @ ry(p) @ rz(y), atol=1e-3)
    # Non-commuting example by hand: roll first (y -> z), then yaw (z stays z).
    np.testing.assert_allclose(
        euler_to_matrix([math.pi / 2, 0, math.pi / 2]) @ [0, 1, 0], [0, 0, 1], atol=1e-15
    )
    # scipy's lowercase 'xyz' is the same extrinsic convention.
    np.testing.assert_allclose(
        euler_to_matrix([r, p, y]),
        Rotation.from_euler("xyz", [r, p, y]).as_matrix(),
        atol=1e-15,
    )


def test_matrix_to_euler_inverts_and_vectorises():
    rng = np.random.default_rng(0)
    rpy = np.stack(
        [
            rng.uniform(-3.1, 3.1, (5, 7)),
            rng.uniform(-1.5, 1.5, (5, 7)),
            rng.uniform(-3.1, 3.1, (5, 7)),
        ],
        axis=-1,
    )
    R = euler_to_matrix(rpy)
    assert R.shape == (5, 7, 3, 3)
    np.testing.assert_allclose(matrix_to_euler(R), rpy, atol=1e-12)
    np.testing.assert_allclose(matrix_to_euler(rx(0.4)), [0.4, 0, 0], atol=1e-15)
    np.testing.assert_allclose(matrix_to_euler(ry(-0.4)), [0, -0.4, 0], atol=1e-15)
    np.testing.assert_allclose(matrix_to_euler(rz(2.0)), [0, 0, 2.0], atol=1e-15)


@pytest.mark.parametrize("pitch", [math.pi / 2, -math.pi / 2])
def test_matrix_to_euler_at_gimbal_lock(pitch):
    R = euler_to_matrix([0.3, pitch, -0.2])
    rpy = matrix_to_euler(R)
    assert rpy[0] == 0.0
    np.testing.assert_allclose(rpy[1], pitch, atol=1e-12)
    np.testing.assert_allclose(euler_to_matrix(rpy), R, atol=1e-12)


def test_euler_shape_errors():
    with pytest.raises(ActionError):
        euler_to_matrix([1.0, 2.0])
    with pytest.raises(ActionError):
        matrix_to_euler(np.eye(4))


# -- ActionSpec --


def test_spec_defaults():
    spec = ActionSpec()
    assert spec.max_translation == 0.05 and spec.max_rotation == 0.5
    assert spec.on_violation == "reject" and spec.strict_gripper is True
    assert spec.gripper_threshold == 0.5 and spec.delta_mode is DeltaMode.INCREMENTAL
    assert spec.max_horizon == 1000


def test_spec_accepts_mode_string():
    assert ActionSpec(delta_mode="ee_frame").delta_mode is DeltaMode.EE_FRAME
    assert DeltaMode("chunk_relative") is DeltaMode.CHUNK_RELATIVE


@pytest.mark.parametrize(
    "field, value",
    [
        ("max_translation", 0.0),
        ("max_translation", -0.1),
        ("max_translation", float("nan")),
        ("max_translation", "0.05"),
        ("max_rotation", 0.0),
        ("max_rotation", 4.0),
        ("max_rotation", float("inf")),
        ("max_rotation", True),
        ("on_violation", "warn"),
        ("strict_gripper", "yes"),
        ("gripper_threshold", float("nan")),
        ("delta_mode", "world"),
        ("max_horizon", 0),
        ("max_horizon", 2.5),
        ("max_horizon", True),
    ],
)
def test_spec_rejects_bad_fields(field, value):
    with pytest.raises(ConfigError, match=field):
        ActionSpec(**{field: value})


# -- malformed chunks --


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


@pytest.mark.parametrize(
    "value, text", [(float("nan"), "NaN"), (float("inf"), "+inf"), (-float("inf"), "-inf")]
)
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


# -- accepted inputs --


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


# -- clipping --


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


# -- chunk-relative bounds: on the step-to-step change --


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
    rel = chunk_from_poses(
        poses, anchor.base_pose, np.zeros((20, 2)), ActionSpec(delta_mode=DeltaMode.CHUNK_RELATIVE)
    )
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


# -- anchors --


def test_anchor_validation():
    good = np.stack([np.eye(4), np.eye(4)])
    ChunkAnchor(ee_poses=good, base_pose=np.eye(4))
    with pytest.raises(ActionError, match="shape"):
        ChunkAnchor(ee_poses=np.eye(4), base_pose=np.eye(4))
    with pytest.raises(ActionError, match="shape"):
        ChunkAnchor(ee_poses=good, base_pose=np.eye(3))
    bad = good.copy()
    bad[1, 0, 3] = np.nan
    with pytest.raises(ActionError, match="non-finite"):
        ChunkAnchor(ee_poses=bad, base_pose=np.eye(4))
    bad = good.copy()
    bad[1, :3, :3] *= 2.0
    with pytest.raises(ActionError, match="right arm"):
        ChunkAnchor(ee_poses=bad, base_pose=np.eye(4))
    mirrored = np.diag([1.0, 1.0, -1.0, 1.0])
    with pytest.raises(ActionError, match="rigid"):
        ChunkAnchor(ee_poses=good, base_pose=mirrored)
    with pytest.raises(ActionError):
        ChunkAnchor(ee_poses="left", base_pose=None)


# -- delta math --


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


def test_incremental_two_steps_compose():
    anchor = ChunkAnchor(
        ee_poses=np.stack([pose(rx(0.2), (0.3, 0.2, 1.0)), pose()]), base_pose=np.eye(4)
    )
    a = raw(2)
    a[0, :6] = [0.01, 0.0, -0.02, 0.1, 0.0, 0.0]
    a[1, :6] = [0.0, 0.03, 0.0, 0.0, 0.0, 0.4]
    targets = ActionChunk.from_array(a).to_targets(anchor)
    R0 = rx(0.2)
    np.testing.assert_allclose(targets[0, 0, :3, :3], rx(0.1) @ R0, atol=1e-15)
    np.testing.assert_allclose(targets[1, 0, :3, :3], rz(0.4) @ rx(0.1) @ R0, atol=1e-15)
    np.testing.assert_allclose(targets[1, 0, :3, 3], [0.31, 0.23, 0.98], atol=1e-15)
    # The right arm did not move.
    np.testing.assert_allclose(targets[:, 1], np.stack([np.eye(4)] * 2), atol=1e-15)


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
    np.testing.assert_allclose(targets[0, 0, :3, 3], ee_world[:3, 3] + [0, 0.01, 0], atol=1e-15)
    np.testing.assert_allclose(targets[0, 0, :3, :3], ee_world[:3, :3], atol=1e-15)
    # A base-frame roll is a rotation about world +y, applied on the left.
    np.testing.assert_allclose(targets[0, 1, :3, :3], ry(0.2) @ ee_world[:3, :3], atol=1e-15)
    np.testing.assert_allclose(targets[0, 1, :3, 3], ee_world[:3, 3], atol=1e-15)


def test_ee_frame_uses_the_ee_axes():
    ee = pose(ry(-math.pi / 2), (0.5, 0.0, 1.0))  # EE x axis points along world +z
    np.testing.assert_allclose(ee[:3, 0], [0, 0, 1], atol=1e-15)
    anchor = ChunkAnchor(ee_poses=np.stack([ee, ee]), base_pose=pose(rz(0.7), (0.2, 0.1, 0)))
    a = raw(2)
    a[0, col("left", "dx")] = 0.01
    a[1, col("left", "dx")] = 0.01
    a[0, col("right", "droll")] = 0.3
    a[1, col("right", "dz")] = 0.02
    ee_spec = ActionSpec(delta_mode=DeltaMode.EE_FRAME)
    targets = ActionChunk.from_array(a, ee_spec).to_targets(anchor)
    np.testing.assert_allclose(targets[1, 0, :3, 3], [0.5, 0.0, 1.02], atol=1e-15)
    R1 = ee[:3, :3] @ rx(0.3)  # rotation about the EE's own x axis, on the right
    np.testing.assert_allclose(targets[0, 1, :3, :3], R1, atol=1e-15)
    # Step 1 translates along the *rotated* EE z axis.
    np.testing.assert_allclose(targets[1, 1, :3, 3], ee[:3, 3] + 0.02 * R1[:, 2], atol=1e-15)
    # The base pose plays no part in EE-frame mode.
    other = ChunkAnchor(ee_poses=anchor.ee_poses, base_pose=pose(rz(-2.0), (3, -1, 0.2)))
    np.testing.assert_allclose(
        ActionChunk.from_array(a, ee_spec).to_targets(other), targets, atol=1e-12
    )
    # Contrast: incremental mode with an unyawed base moves along world x.
    flat = ChunkAnchor(ee_poses=anchor.ee_poses, base_pose=np.eye(4))
    inc = ActionChunk.from_array(a).to_targets(flat)
    np.testing.assert_allclose(inc[1, 0, :3, 3], [0.52, 0.0, 1.0], atol=1e-15)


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
        np.testing.assert_allclose(
            targets, reference_targets(chunk.deltas, mode, anchor), atol=1e-12
        )
        # chunk -> targets -> chunk
        poses = np.concatenate([anchor.ee_poses[None], targets])
        back = chunk_from_poses(poses, anchor.base_pose, chunk.gripper, spec)
        np.testing.assert_allclose(back.deltas, chunk.deltas, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(back.gripper, chunk.gripper)
        assert back.spec is spec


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
    np.testing.assert_allclose(chunk.deltas[0, 0], [0.2, 0, 0, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(chunk.deltas[0, 1], [0, 0, 0, 0, 0, 0.9], atol=1e-15)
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


# -- hypothesis: nothing but ActionError, whatever comes in --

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
ragged = st.lists(
    st.lists(st.floats(-0.01, 0.01), min_size=13, max_size=15), min_size=1, max_size=4
)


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


# -- hypothesis round trip --

unit = st.floats(-1.0, 1.0, allow_nan=False)


@HYPO
@given(
    mode=st.sampled_from(MODES),
    scaled=hnp.arrays(
        np.float64, st.tuples(st.integers(1, 12), st.just(2), st.just(6)), elements=unit
    ),
    base_yaw=st.floats(-math.pi, math.pi),
    base_xy=st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
    ee_rpy=hnp.arrays(np.float64, (2, 3), elements=st.floats(-3.1, 3.1)),
    ee_p=hnp.arrays(np.float64, (2, 3), elements=st.floats(-2, 2)),
)
def test_round_trip_hypothesis(mode, scaled, base_yaw, base_xy, ee_rpy, ee_p):
    spec = ActionSpec(delta_mode=mode)
    deltas = scaled * np.array([spec.max_translation] * 3 + [spec.max_rotation] * 3)
    ee = np.stack(
        [pose(Rotation.from_euler("xyz", ee_rpy[i]).as_matrix(), ee_p[i]) for i in range(2)]
    )
    anchor = ChunkAnchor(ee_poses=ee, base_pose=pose(rz(base_yaw), (*base_xy, 0.0)))
    chunk = ActionChunk(deltas, np.zeros((len(deltas), 2)), spec)
    targets = chunk.to_targets(anchor)
    back = chunk_from_poses(
        np.concatenate([ee[None], targets]), anchor.base_pose, chunk.gripper, spec
    )
    np.testing.assert_allclose(back.deltas, deltas, rtol=0, atol=1e-9)
    np.testing.assert_allclose(back.to_targets(anchor), targets, rtol=0, atol=1e-9)
