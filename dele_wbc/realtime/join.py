r"""The join of two chunks: the frozen prefix, the splice and the re-anchoring.

Chunk k (anchored at the anchor ``A_k`` measured at its observation) has the
world-frame targets ``W^k_j``, row j = 0..H-1 (``chunk_to_targets``). When
chunk k + 1 is requested, ``s`` of its rows have been reached; the rows
``s..H-1`` are the **prefix**, re-expressed as rows of a chunk anchored at the
new observation's anchor ``A_o`` (:func:`prefix_at`):

    prefix = chunk_from_poses([T_ee(A_o), W^k_s, ..., W^k_{H-1}], T_b(A_o))

in the chunk's own ``DeltaMode``, so ``chunk_to_targets(prefix, A_o)`` gives back
``W^k_s..`` to round-off. The ``d`` rows the robot executes while chunk k + 1
is computed are the prefix's first ``d``; the chunk that arrives is **spliced**
(:func:`splice`): its rows ``0..d-1`` become the prefix's, the rest stay, and
its targets are the spliced chunk's, ``W^{k+1} = chunk_to_targets(splice, A_o)``.
What the rows after ``d`` mean therefore follows the mode:

    INCREMENTAL     W_j = W_{j-1} (+) dp_j, dR_j: steps from the pose the prefix reached
    CHUNK_RELATIVE  W_j = T_b P_0 (+) dp_j, dR_j: offsets from the observed pose, the prefix aside
    EE_FRAME        W_j = W_{j-1} (x) (dp_j, dR_j) in the tool frame of the pose the prefix reached

(the translation steps and offsets are in the observed chassis frame). The
controller plans from the state the trajectory reaches at the switch, ``S``
(its anchor ``A_s``, the tool poses of the commanded joint positions), so the
rows after ``d`` are **re-anchored** there (:func:`reanchor`):

    chunk_s = chunk_from_poses([T_ee(A_s), W^{k+1}_d, ..., W^{k+1}_{H-1}], T_b(A_s)).

Row 0 of ``chunk_s`` goes from the pose reached to the target of row ``d``:
in ``INCREMENTAL`` ``dp_0 = p_d - p_s`` (with ``p`` in the switch's chassis
frame), in ``CHUNK_RELATIVE`` every row becomes an offset from ``p_s`` and
``R_s``, in ``EE_FRAME`` row 0 is expressed in the tool frame at ``S``; the
later rows keep their targets exactly. The targets are what the policy asked
for from its observation; only their expression changes.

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
    """``chunk`` with its first ``prefix.delay`` rows replaced by the prefix's (unclipped).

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
