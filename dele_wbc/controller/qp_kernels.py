"""The compiled glue of one whole-body QP solve (numba): assembly, active bounds, pose errors.

On 23 dof each NumPy call costs more than the arithmetic it does, so the mink
backend (:mod:`.mink_backend`, whose docstring states the QP) hands these loops to
numba: :func:`assemble_qp` writes H, c and the boxes on dq, :func:`active_bounds`
says which limits bind a step, :func:`site_pose_errors` measures both hands against
their targets. Each is cached on disk (``cache=True``) after its first compile.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["CONFIGURATION_GAIN", "active_bounds", "assemble_qp", "site_pose_errors"]

CONFIGURATION_GAIN = 0.95  # mink.ConfigurationLimit's default gain


@njit(cache=True)
def assemble_qp(
    jac,
    jlog,
    xmat,
    error,
    neg_cost,
    diag,
    posture_cost2,
    q,
    posture_target,
    step_max,
    upper_step,
    lower_step,
    H,
    c,
    lb,
    ub,
):  # pragma: no cover - compiled
    """H, c and the bounds of the module docstring's QP, written into ``H, c, lb, ub``.

    Per arm a (rows 6a .. 6a + 5 of ``jac``, MuJoCo's world-frame site Jacobians),
    ``W_a = -cost * jlog_a Ad(R_a^T) J_a`` and ``w_a = -cost * e_a`` (mink's weighted
    FrameTask residual, gain 1); then ``H = sum_a W_a^T W_a + diag`` and ``c =
    posture_cost^2 (q - q_posture) - sum_a w_a^T W_a``; ``ub = min(v dt, 0.95 q_max -
    0.95 q)`` and ``lb = max(-v dt, 0.95 q_min - 0.95 q)`` (``upper_step`` and
    ``lower_step`` hold ``0.95 q_max``, ``0.95 q_min``). Compiled: on 23 dof this is a
    fraction of the dozen NumPy calls it replaces.
    """
    nv = jac.shape[1]
    W = np.empty((12, nv))
    w = np.empty(12)
    local = np.empty((6, nv))
    for a in range(2):
        R = xmat[a]  # row-major: R[3 k + i] = R_ki, so (R^T)_ik = R[3 k + i]
        for block in range(2):
            top = 6 * a + 3 * block
            for i in range(3):
                for j in range(nv):
                    local[3 * block + i, j] = (
                        R[i] * jac[top, j] + R[3 + i] * jac[top + 1, j] + R[6 + i] * jac[top + 2, j]
                    )
        for i in range(6):
            for j in range(nv):
                total = 0.0
                for k in range(6):
                    total += jlog[a, i, k] * local[k, j]
                W[6 * a + i, j] = neg_cost[i] * total
            w[6 * a + i] = neg_cost[i] * error[a, i]
    for i in range(nv):
        for j in range(i, nv):
            total = 0.0
            for r in range(12):
                total += W[r, i] * W[r, j]
            H[i, j] = total
            H[j, i] = total
        H[i, i] += diag[i]
    for j in range(nv):
        total = 0.0
        for r in range(12):
            total += w[r] * W[r, j]
        c[j] = posture_cost2[j] * (q[j] - posture_target[j]) - total
        ub[j] = min(step_max[j], upper_step[j] - CONFIGURATION_GAIN * q[j])
        lb[j] = max(-step_max[j], lower_step[j] - CONFIGURATION_GAIN * q[j])


@njit(cache=True)
def active_bounds(dq, lb, ub, G, h, tolerance):  # pragma: no cover - compiled
    """(a joint bound is active, a collision row is active): slack below ``tolerance``."""
    joint = False
    for j in range(len(dq)):
        if ub[j] - dq[j] < tolerance or dq[j] - lb[j] < tolerance:
            joint = True
            break
    collision = False
    for r in range(G.shape[0]):
        slack = h[r]
        for j in range(len(dq)):
            slack -= G[r, j] * dq[j]
        if slack < tolerance:
            collision = True
            break
    return joint, collision


@njit(cache=True)
def site_pose_errors(site_xpos, site_xmat, sites, targets):  # pragma: no cover - compiled
    """``backend.pose_errors`` of the sites ``sites`` (2,) against ``targets`` (2, 4, 4)."""
    dp = np.empty(2)
    dr = np.empty(2)
    for a in range(2):
        s = sites[a]
        total = 0.0
        for i in range(3):
            d = site_xpos[s, i] - targets[a, i, 3]
            total += d * d
        dp[a] = np.sqrt(total)
        trace = 0.0
        for i in range(3):
            for k in range(3):
                trace += site_xmat[s, 3 * i + k] * targets[a, i, k]
        dr[a] = np.arccos(min(max(0.5 * (trace - 1.0), -1.0), 1.0))
    return dp, dr
