"""Rigid transforms: reading 4x4 poses (finite, rigid, else ``ActionError``) and inverting them.

A pose is rigid when ``|R^T R - I| <= 1e-6``, ``det R > 0`` and its last row is
``[0 0 0 1]``; its inverse is ``[R^T, -R^T p]``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ActionError
from ._read import _as_real_array

# Poses must be rigid to this tolerance (orthonormal rotation, [0 0 0 1] row).
_RIGID_TOL = 1e-6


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
