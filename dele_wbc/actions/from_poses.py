"""Poses to a chunk: ``chunk_from_poses``, the inverse of ``chunk_to_targets``.

With ``P_k = T_b^-1 poses[k]`` (``p_k``, ``R_k``), the deltas are:

- ``INCREMENTAL``: ``dp_k = p_k - p_{k-1}``, ``d_k = euler(R_k R_{k-1}^T)``;
- ``CHUNK_RELATIVE``: ``dp_k = p_k - p_0``, ``d_k = euler(R_k R_0^T)``;
- ``EE_FRAME``: ``dp_k = R_{k-1}^T (p_k - p_{k-1})``, ``d_k = euler(R_{k-1}^T R_k)``.

This is how datasets and scripted experts label their motion; the bounds are
not checked (``ActionChunk.violations`` lists them).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ActionError
from ._read import _as_real_array, _gripper_bits
from ._rigid import _inverse, _read_poses
from .chunk import ActionChunk
from .euler import matrix_to_euler
from .layout import ARMS
from .spec import ActionSpec, DeltaMode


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
