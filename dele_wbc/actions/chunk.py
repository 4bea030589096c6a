"""``ActionChunk``: a validated chunk of H action steps for both arms.

``ActionChunk.from_array`` reads a policy's raw (H, 14) output (see ``layout``)
and checks everything: shape, dtype, finiteness, gripper bits and, per the
spec, the bounds (reject, or clip and report; see ``bounds``).
``ActionChunk.hold`` is the safe all-zero chunk. ``to_targets`` turns a chunk
into world-frame EE targets from a ``ChunkAnchor`` (see ``targets``).
:func:`chunk_or_raw` is what a policy returns: the validated chunk, or the raw
array that the environment refuses (it holds and says why).

Errors: everything here that reads user input raises ``ActionError`` (a
``ValueError``) and nothing else.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ActionError
from ._read import _as_real_array, _describe, _gripper_bits, _more, _readonly
from .bounds import _clip, _find_violations
from .layout import ACTION_DIM, ARM_DIM, ARMS, COMPONENTS, DELTA_DIM, GRIPPER
from .spec import ActionSpec

if TYPE_CHECKING:
    from .anchor import ChunkAnchor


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
            raise ActionError(f"ActionChunk.deltas has shape {deltas.shape}, expected (H, 2, 6) with H >= 1")
        horizon = deltas.shape[0]
        if horizon > self.spec.max_horizon:
            raise ActionError(f"horizon {horizon} exceeds the spec's max_horizon {self.spec.max_horizon}")
        bad = ~np.isfinite(deltas)
        if bad.any():
            k, arm, c = np.argwhere(bad)[0]
            raise ActionError(
                f"ActionChunk.deltas: step {k}, {ARMS[arm]} arm, {COMPONENTS[c]} is "
                f"{_describe(deltas[k, arm, c])}{_more(int(bad.sum()))}"
            )
        gripper = _as_real_array(self.gripper, "ActionChunk.gripper", allow_bool=True)
        if gripper.shape != (horizon, 2):
            raise ActionError(f"ActionChunk.gripper has shape {gripper.shape}, expected ({horizon}, 2)")
        # Stored bits are exactly 0 or 1 whatever the spec's gripper rule.
        gripper = _gripper_bits(gripper, True, 0.5, "ActionChunk.gripper")
        object.__setattr__(self, "deltas", _readonly(deltas))
        object.__setattr__(self, "gripper", _readonly(gripper))
        if not isinstance(self.clipped, (tuple, list)) or not all(isinstance(r, str) for r in self.clipped):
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
            raise ActionError(f"action array has shape {arr.shape}, expected (H, {ACTION_DIM}) or ({ACTION_DIM},)")
        horizon = arr.shape[0]
        if horizon < 1:
            raise ActionError("action array is empty: H = 0 steps, expected H >= 1")
        if horizon > spec.max_horizon:
            raise ActionError(f"action array has H = {horizon} steps, more than max_horizon {spec.max_horizon}")
        steps = arr.reshape(horizon, 2, ARM_DIM)
        bad = ~np.isfinite(steps)
        if bad.any():
            k, arm, c = np.argwhere(bad)[0]
            raise ActionError(
                f"step {k}, {ARMS[arm]} arm, {COMPONENTS[c]} is {_describe(steps[k, arm, c])}{_more(int(bad.sum()))}"
            )
        gripper = _gripper_bits(steps[..., GRIPPER], spec.strict_gripper, spec.gripper_threshold, "action array")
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
        # Imported here because ``targets`` imports ``ActionChunk`` (its type check).
        from .targets import chunk_to_targets

        return chunk_to_targets(self, anchor)


def chunk_or_raw(actions: Any, spec: ActionSpec | None = None) -> ActionChunk | Any:
    """``ActionChunk.from_array(actions, spec)``, or ``actions`` itself where that raises
    ``ActionError``: a policy's return, which the environment refuses with the reason
    (``isinstance(result, ActionChunk)`` tells a policy to count a fault)."""
    try:
        return ActionChunk.from_array(actions, spec)
    except ActionError:
        return actions
