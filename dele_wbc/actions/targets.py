"""A chunk to world-frame EE targets: the ``DeltaMode`` recursions.

The anchor's EE poses are first expressed in the chunk-start chassis frame,
``P_0 = T_b^-1 T_ee``; the mode's recursion runs there (``p_k``, ``R_k`` are
the base-frame position and rotation of ``P_k``, ``dp_k`` and ``d_k`` step k's
translation and Euler delta)::

    INCREMENTAL     p_k = p_{k-1} + dp_k            R_k = R(d_k) @ R_{k-1}
    CHUNK_RELATIVE  p_k = p_0 + dp_k                R_k = R(d_k) @ R_0
    EE_FRAME        p_k = p_{k-1} + R_{k-1} dp_k    R_k = R_{k-1} @ R(d_k)

and the targets are ``T_b P_k``, k = 1..H. ``from_poses`` is the inverse.
"""

from __future__ import annotations

import numpy as np

from ..errors import ActionError
from ._rigid import _inverse
from .anchor import ChunkAnchor
from .chunk import ActionChunk
from .euler import euler_to_matrix
from .layout import ROTATION, TRANSLATION
from .spec import DeltaMode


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
