"""The chunk's configuration: ``DeltaMode`` and ``ActionSpec``.

``DeltaMode`` says how a step's delta relates to the poses before it (the
recursions are in its docstring); ``ActionSpec`` holds the per-step bounds,
the reaction to a violation (reject or clip), the gripper rule, the delta mode
and the largest horizon. ``ActionSpec`` raises ``ConfigError`` for a bad field,
naming ``ActionSpec.field = value`` and what it allows (:mod:`dele_wbc._fields`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Literal

from .._fields import Choice, Flag, Integer, Real, check_fields, checked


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

    max_translation: float = checked(Real(0.0, math.inf, open_low=True, allow_inf=True, unit="m"), 0.05)
    max_rotation: float = checked(Real(0.0, math.pi, open_low=True, unit="rad"), 0.5)
    on_violation: Literal["reject", "clip"] = checked(Choice(("reject", "clip")), "reject")
    strict_gripper: bool = checked(Flag(), True)
    gripper_threshold: float = checked(Real(), 0.5)
    delta_mode: DeltaMode = checked(Choice(DeltaMode), DeltaMode.INCREMENTAL)
    max_horizon: int = checked(Integer(1), 1000)

    def __post_init__(self) -> None:
        check_fields(self)
