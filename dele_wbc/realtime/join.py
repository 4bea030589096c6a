r"""The join of two chunks: the frozen prefix, the splice and the re-anchoring.

Chunk k (anchored at the anchor ``A_k`` measured at its observation) has the
world-frame targets ``W^k_j``, row j = 0..H-1 (``chunk_to_targets``). When
chunk k + 1 is requested, ``s`` of its rows have been reached; the rows
``s..H-1`` are the **prefix**, re-expressed as rows of a chunk anchored at the
new observation's anchor ``A_o`` (:func:`prefix_at`):

    prefix = chunk_from_poses([T_ee(A_o), W^k_s, ..., W^k_{H-1}], T_b(A_o))

in the chunk's own ``DeltaMode``, so ``chunk_to_targets(prefix, A_o)`` gives back
``W^k_s..`` to round-off. The robot executes the prefix's first ``d`` rows
while chunk k + 1 is computed; chunk k + 1 (anchored at ``A_o``, the anchor the
policy saw) takes over at row ``d``, with the targets it asked for from its
observation, ``W^{k+1}_j = chunk_to_targets(chunk, A_o)[j]``, ``j >= d``. The
controller plans from the state ``S`` the trajectory reaches at the switch (its
anchor ``A_s``: the tool poses of the commanded joint positions), so these rows
are **re-anchored** there (:func:`reanchor`):

    chunk_s = chunk_from_poses([T_ee(A_s), W^{k+1}_d, ..., W^{k+1}_{H-1}], T_b(A_s)).

The targets stay; only their expression changes. Per ``DeltaMode`` (``p``, ``R``
in the switch's chassis frame, ``s`` the pose reached; row ``j`` of ``chunk_s``
is row ``d + j`` of the chunk):

    INCREMENTAL     dp'_0 = p_d - p_s,          R(d'_0) = R_d R_s^T;       later rows: the chunk's steps
    CHUNK_RELATIVE  dp'_j = p_{d+j} - p_s,      R(d'_j) = R_{d+j} R_s^T   (every row: offsets from s)
    EE_FRAME        dp'_0 = R_s^T (p_d - p_s),  R(d'_0) = R_s^T R_d;       later rows: the chunk's steps

(the later rows are the chunk's own to round-off when the chassis frame at the
switch is the observation's; otherwise rotated into it). Keeping the increments
instead of the targets would drop the motion of the chunk's first ``d`` rows:
a chunk that reaches its goal within ``d`` rows would never reach it. A policy
that chunks in real time makes its first ``d`` rows the prefix's
(:func:`splice`, the executed chunk), and then both readings agree.

:class:`JoinFigures` measures a join: the jumps of the commanded joint
position, velocity and acceleration between the old trajectory at the switch
and the new one at its start, the last two against the robot's limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..actions import ActionChunk, ChunkAnchor, ChunkPrefix, chunk_from_poses
from ..actions.layout import ACTION_DIM, ARM_DIM, DELTA_DIM, GRIPPER
from ..errors import ActionError
from ..limits import JointLimits

__all__ = ["JoinFigures", "prefix_at", "reanchor", "splice"]


def reanchor(targets: np.ndarray, gripper: np.ndarray, anchor: ChunkAnchor, spec) -> ActionChunk:
    """The chunk that drives the tools from ``anchor`` through ``targets`` (m, 2, 4, 4),
    with ``gripper`` (m, 2), in ``spec``'s mode; bounds not checked (see the module docstring)."""
    targets = np.asarray(targets, dtype=float)
    if targets.ndim != 4 or targets.shape[0] < 1:
        raise ActionError(f"reanchor needs (m, 2, 4, 4) targets with m >= 1, got shape {targets.shape}")
    poses = np.concatenate([np.asarray(anchor.ee_poses)[None], targets], axis=0)
    return chunk_from_poses(poses, anchor.base_pose, gripper, spec)


def prefix_at(targets: np.ndarray, gripper: np.ndarray, anchor: ChunkAnchor, spec, delay: int) -> ChunkPrefix:
    """The unexecuted rows (their ``targets`` and ``gripper``) as a :class:`ChunkPrefix`
    anchored at ``anchor``, with ``delay`` of them executed before the next chunk."""
    if len(targets) == 0:
        return ChunkPrefix(np.zeros((0, ACTION_DIM)), delay)
    return ChunkPrefix(reanchor(targets, gripper, anchor, spec).to_array(), delay)


def splice(chunk: ActionChunk, prefix: ChunkPrefix) -> ActionChunk:
    """``chunk`` with its first ``prefix.delay`` rows replaced by the prefix's (unclipped):
    the chunk as it is executed, the old trajectory running its first ``d`` rows.

    Raises:
        ActionError: the chunk is not longer than the delay.
    """
    d = prefix.delay
    if d == 0:
        return chunk
    if chunk.horizon <= d:
        raise ActionError(f"a chunk of {chunk.horizon} steps cannot follow a delay of {d} steps")
    rows = chunk.to_array().copy()
    rows[:d] = prefix.actions[:d]
    steps = rows.reshape(chunk.horizon, 2, ARM_DIM)
    return ActionChunk(deltas=steps[..., :DELTA_DIM], gripper=steps[..., GRIPPER], spec=chunk.spec)


@dataclass(frozen=True)
class JoinFigures:
    """The commanded motion's jumps at one join (old trajectory's end, new one's start).

    Attributes:
        position_jump: ``max_i |q_new_i - q_old_i|`` [rad or m].
        velocity_jump: ``max_i |qd_new_i - qd_old_i|``.
        velocity_ratio: ``max_i |qd_new_i - qd_old_i| / v_i``, ``v`` the velocity limits.
        acceleration_ratio: ``max_i |qdd_new_i - qdd_old_i| / a_i``, ``a`` the acceleration limits.
    """

    position_jump: float
    velocity_jump: float
    velocity_ratio: float
    acceleration_ratio: float

    @classmethod
    def between(cls, old: tuple, new: tuple, limits: JointLimits) -> JoinFigures:
        """From ``old = (q, qd, qdd)`` at the switch and ``new = (q, qd, qdd)`` at its start."""
        dq, dqd, dqdd = (np.abs(np.asarray(b, float) - np.asarray(a, float)) for a, b in zip(old, new, strict=True))
        return cls(
            position_jump=float(dq.max()),
            velocity_jump=float(dqd.max()),
            velocity_ratio=float((dqd / limits.velocity).max()),
            acceleration_ratio=float((dqdd / limits.acceleration).max()),
        )
