"""``ChunkPrefix``: what the robot will still execute while the next chunk is computed.

In asynchronous execution the next chunk is requested from an observation taken
while the current chunk still runs. The policy is told the ``m`` action steps of
the current chunk that were not executed when the observation was taken,
re-expressed as the first ``m`` rows of a chunk anchored at that observation
(same layout and ``DeltaMode`` as any chunk; see ``targets``), and the delay
``d`` (``0 <= d <= m``): the number of those steps that will have run when the
new chunk takes over. Real-time chunking freezes the new chunk's first ``d``
steps to ``actions[:d]`` and guides the steps after them towards the rest.

:meth:`ChunkPrefix.splice` writes those ``d`` rows into a policy's output,
limited to the spec's per-step bounds (``bounds``): they are executed whatever
the policy says, and a prefix re-anchored at a hand that lags its commanded
path can step past a bound, which must not get the whole chunk refused.

Errors: ``ActionError`` for a bad array or delay.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ActionError
from ._read import _as_real_array, _readonly
from .bounds import _clip
from .layout import ACTION_DIM, ARM_DIM, DELTA_DIM
from .spec import ActionSpec


@dataclass(frozen=True, eq=False)
class ChunkPrefix:
    """The current chunk's unexecuted steps, anchored at the new observation.

    Attributes:
        actions: (m, 14) float64 rows in the action layout, read-only; ``m >= 0``.
        delay: ``d``, the number of leading rows that will be executed before the
            new chunk takes over, ``0 <= d <= m``.
    """

    actions: np.ndarray
    delay: int

    def __post_init__(self) -> None:
        actions = _as_real_array(self.actions, "ChunkPrefix.actions")
        if actions.ndim != 2 or actions.shape[1] != ACTION_DIM:
            raise ActionError(f"ChunkPrefix.actions has shape {actions.shape}, expected (m, {ACTION_DIM})")
        if not np.isfinite(actions).all():
            raise ActionError("ChunkPrefix.actions has a non-finite value")
        if isinstance(self.delay, bool) or not isinstance(self.delay, (int, np.integer)):
            raise ActionError(f"ChunkPrefix.delay must be an int, got {type(self.delay).__name__}")
        if not 0 <= int(self.delay) <= actions.shape[0]:
            raise ActionError(f"ChunkPrefix.delay is {self.delay}, expected 0 <= delay <= {actions.shape[0]}")
        object.__setattr__(self, "actions", _readonly(actions))
        object.__setattr__(self, "delay", int(self.delay))

    @classmethod
    def empty(cls) -> ChunkPrefix:
        """No prefix: the synchronous case (nothing runs while the chunk is computed)."""
        return cls(np.zeros((0, ACTION_DIM)), 0)

    def splice(self, actions: np.ndarray, spec: ActionSpec) -> np.ndarray:
        """A float64 copy of ``actions`` (H, 14) with its first ``min(delay, H)`` rows this
        prefix's, their deltas limited to ``spec``'s per-step bounds (their gripper bits as they are).

        An array of another shape is returned as a copy, unchanged, for validation to refuse.
        """
        out = np.array(actions, dtype=np.float64)
        d = min(self.delay, out.shape[0]) if out.ndim == 2 and out.shape[1] == ACTION_DIM else 0
        if d:
            rows = np.array(self.actions[:d]).reshape(d, 2, ARM_DIM)
            rows[..., :DELTA_DIM] = _clip(rows[..., :DELTA_DIM], spec)[0]
            out[:d] = rows.reshape(d, ACTION_DIM)
        return out
