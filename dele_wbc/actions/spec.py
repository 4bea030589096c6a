"""The chunk's configuration: ``DeltaMode`` and ``ActionSpec``.

``DeltaMode`` says how a step's delta relates to the poses before it (the
recursions are in its docstring); ``ActionSpec`` holds the per-step bounds,
the reaction to a violation (reject or clip), the gripper rule, the delta mode
and the largest horizon. ``ActionSpec`` raises ``ConfigError`` for a bad field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Literal

import numpy as np

from ..errors import ConfigError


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
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise ConfigError(f"ActionSpec.{name} must be a real number, got {value!r}")
            object.__setattr__(self, name, float(value))
        if not self.max_translation > 0:  # also catches NaN
            raise ConfigError(f"ActionSpec.max_translation must be > 0 m, got {self.max_translation}")
        if not 0 < self.max_rotation <= math.pi:
            raise ConfigError(f"ActionSpec.max_rotation must be in (0, pi] rad, got {self.max_rotation}")
        if not math.isfinite(self.gripper_threshold):
            raise ConfigError(f"ActionSpec.gripper_threshold must be finite, got {self.gripper_threshold}")
        if self.on_violation not in ("reject", "clip"):
            raise ConfigError(f"ActionSpec.on_violation must be 'reject' or 'clip', got {self.on_violation!r}")
        if not isinstance(self.strict_gripper, (bool, np.bool_)):
            raise ConfigError(f"ActionSpec.strict_gripper must be a bool, got {self.strict_gripper!r}")
        object.__setattr__(self, "strict_gripper", bool(self.strict_gripper))
        try:
            mode = DeltaMode(self.delta_mode)
        except ValueError:
            options = ", ".join(repr(m.value) for m in DeltaMode)
            raise ConfigError(f"ActionSpec.delta_mode must be one of {options}, got {self.delta_mode!r}") from None
        object.__setattr__(self, "delta_mode", mode)
        if (
            isinstance(self.max_horizon, bool)
            or not isinstance(self.max_horizon, (int, np.integer))
            or self.max_horizon < 1
        ):
            raise ConfigError(f"ActionSpec.max_horizon must be an int >= 1, got {self.max_horizon!r}")
        object.__setattr__(self, "max_horizon", int(self.max_horizon))
