"""The Euler convention of the rotation deltas.

Extrinsic x-y-z, i.e. yaw-pitch-roll about fixed axes::

    R(r, p, y) = Rz(y) @ Ry(p) @ Rx(r)

Both functions read any real (..., 3) / (..., 3, 3) input and raise
``ActionError`` for anything else.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ActionError
from ._read import _as_real_array

# Below this cos(pitch) the Euler angles are at gimbal lock (|pitch| = pi/2).
_GIMBAL_EPS = 1e-12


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
