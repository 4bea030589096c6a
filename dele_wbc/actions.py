"""The policy's action interface: validated action chunks and their pose targets.

A policy emits a chunk of ``H`` steps, each 14 numbers::

    [left:  dx dy dz droll dpitch dyaw g,
     right: dx dy dz droll dpitch dyaw g]

per arm a translation delta ``dp = (dx, dy, dz)`` [m], an Euler rotation delta
``d = (droll, dpitch, dyaw)`` [rad] and a gripper bit ``g`` (1 = close,
0 = open). Step indices in messages are 0-based rows of the chunk.

Rotation convention (extrinsic x-y-z, i.e. yaw-pitch-roll about fixed axes)::

    R(r, p, y) = Rz(y) @ Ry(p) @ Rx(r)

A chunk is turned into world-frame EE targets with the anchor measured at
chunk start (the EE poses ``T_ee`` and the chassis pose ``T_b``, fixed for the
whole chunk). The anchor's EE poses are first expressed in the chunk-start
chassis frame, ``P_0 = T_b^-1 T_ee``; the mode's recursion runs there
(``p`` and ``R`` below are base-frame position and rotation of ``P_k``), and
the targets are ``T_b P_k``, k = 1..H. See ``DeltaMode`` for the recursions.

Errors: everything in this module that reads user input (chunks, anchors,
poses, gripper bits) raises ``ActionError`` (a ``ValueError``) and nothing
else; ``ActionSpec`` raises ``ConfigError`` for a bad field.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from enum import Enum
from typing import Any, Literal

import numpy as np

from .errors import ActionError, ConfigError

# -- Layout: the one place that knows where each number of a step lives. --

ACTION_DIM = 14
"""Numbers per action step (both arms)."""
ARM_DIM = 7
"""Numbers per arm per step: 3 translation, 3 rotation, 1 gripper."""
DELTA_DIM = 6
"""Pose-delta numbers per arm per step (translation + rotation)."""
ARMS = ("left", "right")
"""Arm order within a step and along the arm axis of every array here."""
ARM_SLICES = (slice(0, ARM_DIM), slice(ARM_DIM, 2 * ARM_DIM))
"""Columns of each arm (ordered like ``ARMS``) in a 14-number step."""
TRANSLATION = slice(0, 3)
"""Translation offsets within an arm's 7 (and within ``ActionChunk.deltas``' last axis)."""
ROTATION = slice(3, 6)
"""Euler rotation offsets within an arm's 7 (and within ``ActionChunk.deltas``' last axis)."""
GRIPPER = 6
"""Gripper offset within an arm's 7."""
COMPONENTS = ("dx", "dy", "dz", "droll", "dpitch", "dyaw", "gripper")
"""Names of an arm's 7 numbers, as error messages and clip reports use them."""

# Values within this much of a bound are not flagged: the chunk-relative step
# changes are recomputed through rotation matrices and carry ~1e-16 round-off.
_BOUND_SLACK = 1e-12
# Poses must be rigid to this tolerance (orthonormal rotation, [0 0 0 1] row).
_RIGID_TOL = 1e-6
# Below this cos(pitch) the Euler angles are at gimbal lock (|pitch| = pi/2).
_GIMBAL_EPS = 1e-12


# -- Euler angles. --


def euler_to_matrix(rpy: Any) -> np.ndarray:
    """Rotation matrices ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (extrinsic x-y-z).

    Args:
        rpy: (..., 3) roll, pitch, yaw [rad].

    Returns:
        (..., 3, 3) rotation matrices, float64.
    """
    rpy = _as_real_array(rpy, "euler_to_matrix input")
    if rpy.ndim < 1 or rpy.shape[-1] != 3:
        raise ActionError(f"euler_to_matrix expects (..., 3) angles, got shape {rpy.shape}")
    cr, cp, cy = np.cos(rpy[..., 0]), np.cos(rpy[..., 1]), np.cos(rpy[..., 2])
    sr, sp, sy = np.sin(rpy[..., 0]), np.sin(rpy[..., 1]), np.sin(rpy[..., 2])
    R = np.empty(rpy.shape[:-1] + (3, 3))
    R[..., 0, 0] = cy * cp
    R[..., 0, 1] = cy * sp * sr - sy * cr
    R[..., 0, 2] = cy * sp * cr + sy * sr
    R[..., 1, 0] = sy * cp
    R[..., 1, 1] = sy * sp * sr + cy * cr
    R[..., 1, 2] = sy * sp * cr - cy * sr
    R[..., 2, 0] = -sp
    R[..., 2, 1] = cp * sr
    R[..., 2, 2] = cp * cr
    return R


def matrix_to_euler(R: Any) -> np.ndarray:
    """Inverse of ``euler_to_matrix``: (roll, pitch, yaw) of rotation matrices.

    With ``R = Rz(y) Ry(p) Rx(r)``: ``p = atan2(-R20, hypot(R00, R10))``,
    ``r = atan2(R21, R22)``, ``y = atan2(R10, R00)``. Ranges: roll and yaw in
    [-pi, pi], pitch in [-pi/2, pi/2]. At gimbal lock (``|p| = pi/2``) roll is
    set to 0 and the whole rotation about the vertical goes into yaw.

    Args:
        R: (..., 3, 3) rotation matrices.

    Returns:
        (..., 3) roll, pitch, yaw [rad], float64.
    """
    R = _as_real_array(R, "matrix_to_euler input")
    if R.ndim < 2 or R.shape[-2:] != (3, 3):
        raise ActionError(f"matrix_to_euler expects (..., 3, 3) matrices, got shape {R.shape}")
    # hypot(R00, R10) = |cos p|, more accurate near |p| = pi/2 than arcsin(-R20).
    cos_p = np.hypot(R[..., 0, 0], R[..., 1, 0])
    pitch = np.arctan2(-R[..., 2, 0], cos_p)
    singular = cos_p < _GIMBAL_EPS
    roll = np.where(singular, 0.0, np.arctan2(R[..., 2, 1], R[..., 2, 2]))
    # At gimbal lock with roll = 0: R01 = -sin y, R11 = cos y.
    yaw = np.where(
        singular,
        np.arctan2(-R[..., 0, 1], R[..., 1, 1]),
        np.arctan2(R[..., 1, 0], R[..., 0, 0]),
    )
    return np.stack([roll, pitch, yaw], axis=-1)


# -- Configuration. --


class DeltaMode(str, Enum):
    """How a step's delta relates to the poses before it.

    ``p_k``, ``R_k`` are the EE position and rotation of step k in the
    chunk-start chassis (base) frame, ``p_0``, ``R_0`` the measured EE pose at
    chunk start, ``dp_k`` and ``d_k`` step k's translation and Euler delta.

    - ``INCREMENTAL`` (default): relative to the previous commanded pose, in
      base-frame axes: ``p_k = p_{k-1} + dp_k``, ``R_k = R(d_k) @ R_{k-1}``.
    - ``CHUNK_RELATIVE``: relative to the chunk-start pose, in base-frame axes:
      ``p_k = p_0 + dp_k``, ``R_k = R(d_k) @ R_0``.
    - ``EE_FRAME``: relative to the previous commanded pose, in that pose's own
      axes: ``p_k = p_{k-1} + R_{k-1} dp_k``, ``R_k = R_{k-1} @ R(d_k)``.
    """

    INCREMENTAL = "incremental"
    CHUNK_RELATIVE = "chunk_relative"
    EE_FRAME = "ee_frame"


@dataclass(frozen=True)
class ActionSpec:
    """Bounds and semantics applied to every chunk.

    Attributes:
        max_translation: bound on each translation component per step [m],
            ``|dx|, |dy|, |dz| <= max_translation``; ``inf`` disables it.
        max_rotation: bound on each Euler component per step [rad], in (0, pi].
        on_violation: ``"reject"`` raises ``ActionError`` naming the first
            violation; ``"clip"`` clips to the bound and records each clip in
            ``ActionChunk.clipped``. Only bounds are clipped: shape, dtype,
            non-finite and gripper errors always raise.
        strict_gripper: gripper values must be exactly 0 or 1. When False, any
            finite value is accepted and thresholded: ``g >= gripper_threshold``
            means 1 (close), below means 0 (open).
        gripper_threshold: threshold of the non-strict gripper (default 0.5).
        delta_mode: see ``DeltaMode``; a string value (``"incremental"``) is
            accepted and converted.
        max_horizon: largest accepted H.

    In ``CHUNK_RELATIVE`` mode every step's offset is relative to the chunk
    start, so the bounds apply to the change between consecutive steps'
    offsets (step 0 against the zero offset): translation ``dp_k - dp_{k-1}``
    and rotation ``euler(R(d_k) R(d_{k-1})^T)``, which is exactly the
    incremental delta of the same motion. A chunk-relative chunk therefore has
    the same physical per-step speed bound as an incremental one. Clipping
    there rate-limits: each offset moves from the previous (clipped) offset
    toward its requested value by at most the bound, so later steps catch up
    with the requested offsets once the motion is slow enough.

    Bounds are compared with an absolute slack of 1e-12 (round-off only).

    Raises:
        ConfigError: a field is outside its documented range.
    """

    max_translation: float = 0.05
    max_rotation: float = 0.5
    on_violation: Literal["reject", "clip"] = "reject"
    strict_gripper: bool = True
    gripper_threshold: float = 0.5
    delta_mode: DeltaMode = DeltaMode.INCREMENTAL
    max_horizon: int = 1000

    def __post_init__(self) -> None:
        for name in ("max_translation", "max_rotation", "gripper_threshold"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(
                value, (int, float, np.floating, np.integer)
            ):
                raise ConfigError(f"ActionSpec.{name} must be a real number, got {value!r}")
            object.__setattr__(self, name, float(value))
        if not self.max_translation > 0:  # also catches NaN
            raise ConfigError(
                f"ActionSpec.max_translation must be > 0 m, got {self.max_translation}"
            )
        if not 0 < self.max_rotation <= math.pi:
            raise ConfigError(
                f"ActionSpec.max_rotation must be in (0, pi] rad, got {self.max_rotation}"
            )
        if not math.isfinite(self.gripper_threshold):
            raise ConfigError(
                f"ActionSpec.gripper_threshold must be finite, got {self.gripper_threshold}"
            )
        if self.on_violation not in ("reject", "clip"):
            raise ConfigError(
                f"ActionSpec.on_violation must be 'reject' or 'clip', got {self.on_violation!r}"
            )
        if not isinstance(self.strict_gripper, (bool, np.bool_)):
            raise ConfigError(
                f"ActionSpec.strict_gripper must be a bool, got {self.strict_gripper!r}"
            )
        object.__setattr__(self, "strict_gripper", bool(self.strict_gripper))
        try:
            mode = DeltaMode(self.delta_mode)
        except ValueError:
            options = ", ".join(repr(m.value) for m in DeltaMode)
            raise ConfigError(
                f"ActionSpec.delta_mode must be one of {options}, got {self.delta_mode!r}"
            ) from None
        object.__setattr__(self, "delta_mode", mode)
        if (
            isinstance(self.max_horizon, bool)
            or not isinstance(self.max_horizon, (int, np.integer))
            or self.max_horizon < 1
        ):
            raise ConfigError(
                f"ActionSpec.max_horizon must be an int >= 1, got {self.max_horizon!r}"
            )
        object.__setattr__(self, "max_horizon", int(self.max_horizon))


# -- Input reading helpers (every failure becomes ActionError). --


def _as_real_array(value: Any, what: str, allow_bool: bool = False) -> np.ndarray:
    """``value`` as a float64 array; ActionError unless it is real numeric."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            arr = np.asarray(value)
    except Exception as exc:  # ragged lists, objects whose __array__ fails, ...
        raise ActionError(
            f"{what} cannot be read as a numeric array ({type(exc).__name__}: {exc})"
        ) from exc
    kinds = "biuf" if allow_bool else "iuf"
    if arr.dtype.kind not in kinds:
        expected = "bool, int or float" if allow_bool else "real numeric (int or float)"
        raise ActionError(f"{what} has dtype {arr.dtype}; expected {expected}")
    # Overflow (float128 -> float64) gives inf, which the finiteness checks report.
    with np.errstate(all="ignore"):
        return arr.astype(np.float64)


def _describe(value: float) -> str:
    if math.isnan(value):
        return "NaN"
    if math.isinf(value):
        return "+inf" if value > 0 else "-inf"
    return f"{value:.6g}"


def _more(count: int) -> str:
    return f" (and {count - 1} more)" if count > 1 else ""


def _gripper_bits(values: np.ndarray, strict: bool, threshold: float, what: str) -> np.ndarray:
    """(H, 2) float values -> (H, 2) int8 bits: strict 0/1, or ``g >= threshold``."""
    bad = ~np.isfinite(values)
    if bad.any():
        k, arm = np.argwhere(bad)[0]
        raise ActionError(
            f"{what}: step {k}, {ARMS[arm]} arm, gripper is {_describe(values[k, arm])}"
            f"{_more(int(bad.sum()))}"
        )
    if strict:
        bad = (values != 0.0) & (values != 1.0)
        if bad.any():
            k, arm = np.argwhere(bad)[0]
            raise ActionError(
                f"{what}: step {k}, {ARMS[arm]} arm, gripper = {_describe(values[k, arm])} "
                f"is not 0 or 1 (strict_gripper; 1 = close, 0 = open){_more(int(bad.sum()))}"
            )
    return (values >= threshold).astype(np.int8)


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr)  # own copy, so the caller's array cannot change ours
    arr.setflags(write=False)
    return arr


def _check_rigid(T: np.ndarray, what: str, labels: list[str]) -> None:
    """T: (N, 4, 4) finite; ActionError naming the first non-rigid transform."""
    R = T[:, :3, :3]
    with np.errstate(all="ignore"):  # huge entries overflow to inf, which fails the test
        ortho = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(axis=(-1, -2))
        row = np.abs(T[:, 3, :] - np.array([0.0, 0.0, 0.0, 1.0])).max(axis=-1)
        det = np.linalg.det(R)
    bad = (ortho > _RIGID_TOL) | (row > _RIGID_TOL) | (det < 0)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ActionError(
            f"{what}{labels[i]} is not a rigid transform (|R^T R - I| = {ortho[i]:.2g}, "
            f"det R = {det[i]:.3g}, last row off by {row[i]:.2g}); poses are 4x4 homogeneous "
            "matrices"
        )


def _read_poses(value: Any, what: str, shape: tuple[int, ...], labels: list[str]) -> np.ndarray:
    T = _as_real_array(value, what)
    if T.shape != shape:
        raise ActionError(f"{what} has shape {T.shape}, expected {shape}")
    if not np.isfinite(T).all():
        raise ActionError(f"{what} has non-finite entries")
    _check_rigid(T.reshape(-1, 4, 4), what, labels)
    return T


def _inverse(T: np.ndarray) -> np.ndarray:
    """Inverse of rigid transforms (..., 4, 4): [R^T, -R^T p]."""
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out = np.zeros(T.shape)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -(Rt @ T[..., :3, 3:4])[..., 0]
    out[..., 3, 3] = 1.0
    return out


# -- Bounds. --


def _unit(component: int) -> str:
    return "m" if component < 3 else "rad"


def _bounds(spec: ActionSpec) -> np.ndarray:
    return np.array([spec.max_translation] * 3 + [spec.max_rotation] * 3)


def _step_changes(deltas: np.ndarray) -> np.ndarray:
    """Chunk-relative offsets -> per-step changes (H, 2, 6), as incremental deltas."""
    changes = np.empty_like(deltas)
    previous = np.concatenate([np.zeros((1,) + deltas.shape[1:]), deltas[:-1]])
    changes[..., TRANSLATION] = deltas[..., TRANSLATION] - previous[..., TRANSLATION]
    R = euler_to_matrix(deltas[..., ROTATION])
    R_prev = euler_to_matrix(previous[..., ROTATION])
    changes[..., ROTATION] = matrix_to_euler(R @ np.swapaxes(R_prev, -1, -2))
    return changes


def _violation_text(k: int, arm: int, c: int, value: float, bound: float, mode: DeltaMode) -> str:
    where = f"step {k}, {ARMS[arm]} arm, {COMPONENTS[c]}"
    if mode is DeltaMode.CHUNK_RELATIVE:
        since = "the chunk start" if k == 0 else f"step {k - 1}"
        return (
            f"{where} changes by {_describe(value)} since {since}, exceeding the bound "
            f"{bound:.6g} {_unit(c)} (chunk_relative: bounds apply to step-to-step changes)"
        )
    return f"{where} = {_describe(value)} exceeds the bound {bound:.6g} {_unit(c)}"


def _find_violations(deltas: np.ndarray, spec: ActionSpec) -> list[str]:
    bounds = _bounds(spec)
    with np.errstate(all="ignore"):
        per_step = _step_changes(deltas) if spec.delta_mode is DeltaMode.CHUNK_RELATIVE else deltas
        mask = ~(np.abs(per_step) <= bounds + _BOUND_SLACK)  # NaN counts as a violation
    return [
        _violation_text(k, arm, c, float(per_step[k, arm, c]), bounds[c], spec.delta_mode)
        for k, arm, c in np.argwhere(mask)
    ]


def _clip_text(k: int, arm: int, c: int, old: float, new: float, mode: DeltaMode) -> str:
    what = "change" if mode is DeltaMode.CHUNK_RELATIVE else "="
    return (
        f"step {k}, {ARMS[arm]} arm, {COMPONENTS[c]} {what} {_describe(old)} "
        f"clipped to {_describe(new)} {_unit(c)}"
    )


def _clip(deltas: np.ndarray, spec: ActionSpec) -> tuple[np.ndarray, list[str]]:
    bounds = _bounds(spec)
    limit = bounds + _BOUND_SLACK
    reports: list[str] = []
    if spec.delta_mode is not DeltaMode.CHUNK_RELATIVE:
        clipped = np.clip(deltas, -bounds, bounds)
        for k, arm, c in np.argwhere(np.abs(deltas) > limit):
            reports.append(
                _clip_text(k, arm, c, deltas[k, arm, c], clipped[k, arm, c], spec.delta_mode)
            )
        return np.where(np.abs(deltas) > limit, clipped, deltas), reports
    # Chunk-relative: rate-limit each offset against the previous *clipped* one,
    # which is sequential, hence the loop.
    out = deltas.copy()
    prev_t = np.zeros((2, 3))
    prev_R = np.broadcast_to(np.eye(3), (2, 3, 3))
    for k in range(deltas.shape[0]):
        R_k = euler_to_matrix(deltas[k, :, ROTATION])
        change = np.concatenate(
            [
                deltas[k, :, TRANSLATION] - prev_t,
                matrix_to_euler(R_k @ np.swapaxes(prev_R, -1, -2)),
            ],
            axis=-1,
        )
        over = np.abs(change) > limit
        if over.any():
            limited = np.where(over, np.clip(change, -bounds, bounds), change)
            for arm, c in np.argwhere(over):
                reports.append(
                    _clip_text(k, arm, c, change[arm, c], limited[arm, c], spec.delta_mode)
                )
            out[k, :, TRANSLATION] = prev_t + limited[:, TRANSLATION]
            R_k = euler_to_matrix(limited[:, ROTATION]) @ prev_R
            out[k, :, ROTATION] = matrix_to_euler(R_k)
            R_k = euler_to_matrix(out[k, :, ROTATION])  # what later steps will see
        prev_t = out[k, :, TRANSLATION]
        prev_R = R_k
    return out, reports


# -- The chunk. --


@dataclass(frozen=True, eq=False)
class ActionChunk:
    """A validated chunk of H action steps for both arms.

    Build one with ``ActionChunk.from_array`` (checks everything, including
    the spec's bounds), ``ActionChunk.hold`` or ``chunk_from_poses``. The
    constructor itself checks shapes, finiteness and gripper bits but not the
    bounds (``violations()`` lists them).

    Attributes:
        deltas: (H, 2, 6) float64, per step and arm (``ARMS`` order)
            ``dx dy dz droll dpitch dyaw``; read-only.
        gripper: (H, 2) int8 bits, 1 = close, 0 = open; read-only.
        spec: the ``ActionSpec`` the chunk was validated against; its
            ``delta_mode`` says how to read ``deltas``.
        clipped: one human-readable report per clipped component (step, arm,
            component, old value, new value); empty unless clipping happened.
    """

    deltas: np.ndarray
    gripper: np.ndarray
    spec: ActionSpec
    clipped: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.spec, ActionSpec):
            raise ActionError(f"spec must be an ActionSpec, got {type(self.spec).__name__}")
        deltas = _as_real_array(self.deltas, "ActionChunk.deltas")
        if deltas.ndim != 3 or deltas.shape[1:] != (2, DELTA_DIM) or deltas.shape[0] < 1:
            raise ActionError(
                f"ActionChunk.deltas has shape {deltas.shape}, expected (H, 2, 6) with H >= 1"
            )
        horizon = deltas.shape[0]
        if horizon > self.spec.max_horizon:
            raise ActionError(
                f"horizon {horizon} exceeds the spec's max_horizon {self.spec.max_horizon}"
            )
        bad = ~np.isfinite(deltas)
        if bad.any():
            k, arm, c = np.argwhere(bad)[0]
            raise ActionError(
                f"ActionChunk.deltas: step {k}, {ARMS[arm]} arm, {COMPONENTS[c]} is "
                f"{_describe(deltas[k, arm, c])}{_more(int(bad.sum()))}"
            )
        gripper = _as_real_array(self.gripper, "ActionChunk.gripper", allow_bool=True)
        if gripper.shape != (horizon, 2):
            raise ActionError(
                f"ActionChunk.gripper has shape {gripper.shape}, expected ({horizon}, 2)"
            )
        # Stored bits are exactly 0 or 1 whatever the spec's gripper rule.
        gripper = _gripper_bits(gripper, True, 0.5, "ActionChunk.gripper")
        object.__setattr__(self, "deltas", _readonly(deltas))
        object.__setattr__(self, "gripper", _readonly(gripper))
        if not isinstance(self.clipped, (tuple, list)) or not all(
            isinstance(r, str) for r in self.clipped
        ):
            raise ActionError("ActionChunk.clipped must be a tuple of strings")
        object.__setattr__(self, "clipped", tuple(self.clipped))

    @classmethod
    def from_array(cls, a: Any, spec: ActionSpec | None = None) -> ActionChunk:
        """Validate a policy's raw output and build the chunk.

        Args:
            a: (H, 14) or (14,) (one step) array-like, real numeric (ints are
                converted; bool, complex, object and string dtypes are not).
            spec: bounds and semantics; ``ActionSpec()`` if None.

        Raises:
            ActionError: for any input that is not a valid chunk (never any
                other exception). Messages name the step, arm and component.
        """
        spec = ActionSpec() if spec is None else spec
        if not isinstance(spec, ActionSpec):
            raise ActionError(f"spec must be an ActionSpec, got {type(spec).__name__}")
        arr = _as_real_array(a, "action array")
        if arr.ndim == 1 and arr.shape[0] == ACTION_DIM:
            arr = arr.reshape(1, ACTION_DIM)
        if arr.ndim != 2 or arr.shape[1] != ACTION_DIM:
            raise ActionError(
                f"action array has shape {arr.shape}, expected (H, {ACTION_DIM}) or ({ACTION_DIM},)"
            )
        horizon = arr.shape[0]
        if horizon < 1:
            raise ActionError("action array is empty: H = 0 steps, expected H >= 1")
        if horizon > spec.max_horizon:
            raise ActionError(
                f"action array has H = {horizon} steps, more than max_horizon {spec.max_horizon}"
            )
        steps = arr.reshape(horizon, 2, ARM_DIM)
        bad = ~np.isfinite(steps)
        if bad.any():
            k, arm, c = np.argwhere(bad)[0]
            raise ActionError(
                f"step {k}, {ARMS[arm]} arm, {COMPONENTS[c]} is {_describe(steps[k, arm, c])}"
                f"{_more(int(bad.sum()))}"
            )
        gripper = _gripper_bits(
            steps[..., GRIPPER], spec.strict_gripper, spec.gripper_threshold, "action array"
        )
        deltas = steps[..., :DELTA_DIM]
        reports: list[str] = []
        if spec.on_violation == "reject":
            problems = _find_violations(deltas, spec)
            if problems:
                raise ActionError(problems[0] + _more(len(problems)))
        else:
            with np.errstate(all="ignore"):
                deltas, reports = _clip(deltas, spec)
        return cls(deltas=deltas, gripper=gripper, spec=spec, clipped=tuple(reports))

    @classmethod
    def hold(
        cls,
        horizon: int,
        gripper: tuple[int, int] = (0, 0),
        spec: ActionSpec | None = None,
    ) -> ActionChunk:
        """A chunk of ``horizon`` zero deltas with constant gripper bits (left, right).

        Zero deltas keep every target at the chunk-start pose in every
        ``DeltaMode``; the control loop uses this to hold safely on a bad chunk.
        """
        spec = ActionSpec() if spec is None else spec
        if not isinstance(spec, ActionSpec):
            raise ActionError(f"spec must be an ActionSpec, got {type(spec).__name__}")
        if isinstance(horizon, bool) or not isinstance(horizon, (int, np.integer)):
            raise ActionError(f"hold horizon must be an int, got {horizon!r}")
        if not 1 <= horizon <= spec.max_horizon:
            raise ActionError(f"hold horizon must be in [1, {spec.max_horizon}], got {horizon}")
        bits = _as_real_array(gripper, "hold gripper", allow_bool=True)
        if bits.shape != (2,):
            raise ActionError(f"hold gripper has shape {bits.shape}, expected (2,) (left, right)")
        bits = np.broadcast_to(bits, (int(horizon), 2))
        return cls(deltas=np.zeros((int(horizon), 2, DELTA_DIM)), gripper=bits, spec=spec)

    @property
    def horizon(self) -> int:
        """Number of steps H."""
        return self.deltas.shape[0]

    def to_array(self) -> np.ndarray:
        """The chunk in the policy layout, (H, 14) float64 (gripper as 0.0 / 1.0)."""
        steps = np.empty((self.horizon, 2, ARM_DIM))
        steps[..., :DELTA_DIM] = self.deltas
        steps[..., GRIPPER] = self.gripper
        return steps.reshape(self.horizon, ACTION_DIM)

    def violations(self) -> tuple[str, ...]:
        """Every bound violation under ``spec``, as the reject messages word them.

        Empty for a chunk from ``from_array``; a chunk from ``chunk_from_poses``
        (a dataset's) may have some.
        """
        return tuple(_find_violations(self.deltas, self.spec))

    def to_targets(self, anchor: ChunkAnchor) -> np.ndarray:
        """World-frame EE targets (H, 2, 4, 4); see ``chunk_to_targets``."""
        return chunk_to_targets(self, anchor)


# -- Anchor and conversion. --


@dataclass(frozen=True, eq=False)
class ChunkAnchor:
    """What the robot measured at chunk start; fixed for the whole chunk.

    Attributes:
        ee_poses: (2, 4, 4) world poses of the left and right EE frames.
        base_pose: (4, 4) world pose of the chassis (base) frame.

    Poses are 4x4 homogeneous matrices, float64, world frame. They must be
    finite and rigid (``|R^T R - I| <= 1e-6``, ``det R > 0``, last row
    ``[0 0 0 1]``); otherwise ``ActionError``.
    """

    ee_poses: np.ndarray
    base_pose: np.ndarray

    def __post_init__(self) -> None:
        ee = _read_poses(
            self.ee_poses,
            "ChunkAnchor.ee_poses",
            (2, 4, 4),
            [f"[{i}] ({a} arm)" for i, a in enumerate(ARMS)],
        )
        base = _read_poses(self.base_pose, "ChunkAnchor.base_pose", (4, 4), [""])
        object.__setattr__(self, "ee_poses", _readonly(ee))
        object.__setattr__(self, "base_pose", _readonly(base))


def chunk_to_targets(chunk: ActionChunk, anchor: ChunkAnchor) -> np.ndarray:
    """World-frame EE targets of every step, per ``chunk.spec.delta_mode``.

    ``P_0 = T_b^-1 T_ee`` (anchor EE poses in the chunk-start chassis frame),
    then the ``DeltaMode`` recursion gives ``P_1 .. P_H``, returned as
    ``T_b P_k``. Base motion during the chunk does not move the targets.

    Returns:
        (H, 2, 4, 4) float64; ``[k, arm]`` is the target of step k (0-based)
        for ``ARMS[arm]``.
    """
    if not isinstance(chunk, ActionChunk):
        raise ActionError(f"chunk must be an ActionChunk, got {type(chunk).__name__}")
    if not isinstance(anchor, ChunkAnchor):
        raise ActionError(f"anchor must be a ChunkAnchor, got {type(anchor).__name__}")
    base = anchor.base_pose
    start = _inverse(base) @ anchor.ee_poses  # (2, 4, 4) in the base frame
    p0, R0 = start[:, :3, 3], start[:, :3, :3]
    dp = chunk.deltas[..., TRANSLATION]
    dR = euler_to_matrix(chunk.deltas[..., ROTATION])  # (H, 2, 3, 3)
    horizon = chunk.horizon
    mode = chunk.spec.delta_mode
    if mode is DeltaMode.CHUNK_RELATIVE:
        p = p0 + dp
        R = dR @ R0
    elif mode is DeltaMode.INCREMENTAL:
        p = p0 + np.cumsum(dp, axis=0)
        R = np.empty((horizon, 2, 3, 3))
        previous = R0
        for k in range(horizon):
            previous = R[k] = dR[k] @ previous
    else:  # EE_FRAME
        p = np.empty((horizon, 2, 3))
        R = np.empty((horizon, 2, 3, 3))
        prev_p, prev_R = p0, R0
        for k in range(horizon):
            prev_p = p[k] = prev_p + (prev_R @ dp[k][..., None])[..., 0]
            prev_R = R[k] = prev_R @ dR[k]
    local = np.zeros((horizon, 2, 4, 4))
    local[..., :3, :3] = R
    local[..., :3, 3] = p
    local[..., 3, 3] = 1.0
    return base @ local


def chunk_from_poses(
    poses: Any,
    base_pose: Any,
    gripper: Any,
    spec: ActionSpec | None = None,
) -> ActionChunk:
    """The chunk that drives the EE through ``poses``: inverse of ``chunk_to_targets``.

    With ``P_k = T_b^-1 poses[k]`` (``p_k``, ``R_k``), the deltas are:

    - ``INCREMENTAL``: ``dp_k = p_k - p_{k-1}``, ``d_k = euler(R_k R_{k-1}^T)``;
    - ``CHUNK_RELATIVE``: ``dp_k = p_k - p_0``, ``d_k = euler(R_k R_0^T)``;
    - ``EE_FRAME``: ``dp_k = R_{k-1}^T (p_k - p_{k-1})``, ``d_k = euler(R_{k-1}^T R_k)``.

    The bounds are not checked (a dataset's motion is what it is): call
    ``violations()`` on the result to list them, or pass the result's
    ``to_array()`` through ``from_array`` to reject or clip. The gripper is
    read per ``spec`` (strict 0/1, or thresholded).

    Round trip: ``chunk_to_targets(chunk_from_poses(poses, T_b, g), anchor)``
    reproduces ``poses[1:]`` to round-off, wherever the Euler deltas are
    regular (``|pitch| < pi/2``).

    Args:
        poses: (H + 1, 2, 4, 4) world EE poses; row 0 is the chunk start.
        base_pose: (4, 4) world chassis pose at chunk start.
        gripper: (H, 2) gripper values (bool, int or float).
        spec: ``ActionSpec()`` if None; its ``delta_mode`` selects the deltas.

    Raises:
        ActionError: malformed poses or gripper values.
    """
    spec = ActionSpec() if spec is None else spec
    if not isinstance(spec, ActionSpec):
        raise ActionError(f"spec must be an ActionSpec, got {type(spec).__name__}")
    T = _as_real_array(poses, "poses")
    if T.ndim != 4 or T.shape[1:] != (2, 4, 4) or T.shape[0] < 2:
        raise ActionError(f"poses has shape {T.shape}, expected (H + 1, 2, 4, 4) with H >= 1")
    horizon = T.shape[0] - 1
    labels = [f"[{k}, {i}] ({a} arm)" for k in range(horizon + 1) for i, a in enumerate(ARMS)]
    T = _read_poses(T, "poses", T.shape, labels)
    base = _read_poses(base_pose, "base_pose", (4, 4), [""])
    g = _as_real_array(gripper, "gripper", allow_bool=True)
    if g.shape != (horizon, 2):
        raise ActionError(f"gripper has shape {g.shape}, expected ({horizon}, 2)")
    bits = _gripper_bits(g, spec.strict_gripper, spec.gripper_threshold, "gripper")
    local = _inverse(base) @ T
    p, R = local[..., :3, 3], local[..., :3, :3]
    Rt = np.swapaxes(R, -1, -2)
    mode = spec.delta_mode
    if mode is DeltaMode.INCREMENTAL:
        dp = p[1:] - p[:-1]
        dR = R[1:] @ Rt[:-1]
    elif mode is DeltaMode.CHUNK_RELATIVE:
        dp = p[1:] - p[0]
        dR = R[1:] @ Rt[0]
    else:  # EE_FRAME
        dp = (Rt[:-1] @ (p[1:] - p[:-1])[..., None])[..., 0]
        dR = Rt[:-1] @ R[1:]
    deltas = np.concatenate([dp, matrix_to_euler(dR)], axis=-1)
    return ActionChunk(deltas=deltas, gripper=bits, spec=spec)
