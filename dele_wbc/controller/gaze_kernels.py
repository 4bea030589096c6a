"""The compiled kernels of the head gaze (numba): the camera chain, the gaze error and its
Jacobian, the least-squares step, the Gauss-Newton solve.

:mod:`.gaze` states the math and reads the chain from the MjModel (``HeadChain``); these
loops evaluate it. They write into buffers they are handed: on a chain of a dozen bodies an
array allocation costs more than the products it would hold. Each is cached on disk
(``cache=True``) after its first compile.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numba import njit

__all__ = ["camera_pose", "error_jacobian", "least_squares_2x2", "solve_head"]

_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)
_EPS = float(np.finfo(np.float64).eps)


@njit(cache=True, inline="always")
def _multiply(R, B, T):  # pragma: no cover - compiled
    """``R <- R B`` for (3, 3) ``R, B``, through the scratch ``T``."""
    for i in range(3):
        for j in range(3):
            T[i, j] = R[i, 0] * B[0, j] + R[i, 1] * B[1, j] + R[i, 2] * B[2, j]
    R[:, :] = T


@njit(cache=True, inline="always")
def _add_rotated(R, v, scale, x):  # pragma: no cover - compiled
    """``x <- x + scale R v``."""
    for i in range(3):
        x[i] += scale * (R[i, 0] * v[0] + R[i, 1] * v[1] + R[i, 2] * v[2])


@njit(cache=True, inline="always")
def _turn(R, axis, angle, T):  # pragma: no cover - compiled
    """``R <- R Rot(axis, angle)`` (Rodrigues' formula, unit ``axis``), through ``T``."""
    s, k = np.sin(angle), 1.0 - np.cos(angle)
    x, y, z = axis[0], axis[1], axis[2]
    T[0, 0] = 1.0 - k * (y * y + z * z)
    T[0, 1] = k * x * y - s * z
    T[0, 2] = k * x * z + s * y
    T[1, 0] = k * x * y + s * z
    T[1, 1] = 1.0 - k * (x * x + z * z)
    T[1, 2] = k * y * z - s * x
    T[2, 0] = k * x * z - s * y
    T[2, 1] = k * y * z + s * x
    T[2, 2] = 1.0 - k * (x * x + y * y)
    for i in range(3):
        r0, r1, r2 = R[i, 0], R[i, 1], R[i, 2]
        for j in range(3):
            R[i, j] = r0 * T[0, j] + r1 * T[1, j] + r2 * T[2, j]


@njit(cache=True)
def _walk(
    values,
    first,
    last,
    body_pos,
    body_rot,
    jnt_start,
    jnt_type,
    jnt_axis,
    jnt_pos,
    jnt_qpos0,
    head,
    c,
    R,
    axes,
    anchors,
    T,
):  # pragma: no cover - compiled
    """Carries the frame ``(c, R)`` through chain bodies ``first .. last - 1`` at chain-joint
    ``values`` (module docstring), the head joints' world axes and anchors into ``axes,
    anchors`` (2, 3) where it passes them; ``T`` (3, 3): scratch."""
    for b in range(first, last):
        _add_rotated(R, body_pos[b], 1.0, c)
        _multiply(R, body_rot[b], T)
        for j in range(jnt_start[b], jnt_start[b + 1]):
            angle = values[j] - jnt_qpos0[j]
            if jnt_type[j] == _HINGE:
                for k in range(2):
                    if head[k] == j:
                        anchors[k] = c
                        _add_rotated(R, jnt_pos[j], 1.0, anchors[k])
                        axes[k] = 0.0
                        _add_rotated(R, jnt_axis[j], 1.0, axes[k])
                _add_rotated(R, jnt_pos[j], 1.0, c)  # the anchor, which stays put
                _turn(R, jnt_axis[j], angle, T)
                _add_rotated(R, jnt_pos[j], -1.0, c)
            else:  # slide
                _add_rotated(R, jnt_axis[j], angle, c)


@njit(cache=True)
def camera_pose(
    values,
    body_pos,
    body_rot,
    jnt_start,
    jnt_type,
    jnt_axis,
    jnt_pos,
    jnt_qpos0,
    head,
    cam_pos,
    cam_rot,
    c,
    R,
    axes,
    anchors,
    T,
):  # pragma: no cover - compiled
    """The camera's position ``c`` (3,) and orientation ``R`` (3, 3) at chain-joint
    ``values``, the head joints' world axes and anchors into ``axes, anchors`` (2, 3);
    ``T`` (3, 3): scratch."""
    c[:] = 0.0
    R[:, :] = 0.0
    for i in range(3):
        R[i, i] = 1.0
    _walk(
        values,
        0,
        body_pos.shape[0],
        body_pos,
        body_rot,
        jnt_start,
        jnt_type,
        jnt_axis,
        jnt_pos,
        jnt_qpos0,
        head,
        c,
        R,
        axes,
        anchors,
        T,
    )
    _add_rotated(R, cam_pos, 1.0, c)
    _multiply(R, cam_rot, T)


@njit(cache=True, inline="always")
def _cross_dot(a, b, c):  # pragma: no cover - compiled
    """``(a x b) . c``."""
    return (a[1] * b[2] - a[2] * b[1]) * c[0] + (a[2] * b[0] - a[0] * b[2]) * c[1] + (a[0] * b[1] - a[1] * b[0]) * c[2]


@njit(cache=True)
def error_jacobian(c, R, axes, anchors, point, e, J):  # pragma: no cover - compiled
    """The gaze error into ``e`` (2,) and its Jacobian in the head angles into ``J``
    (2, 2) (module docstring)."""
    d0, d1, d2 = point[0] - c[0], point[1] - c[1], point[2] - c[2]
    dist = max(np.sqrt(d0 * d0 + d1 * d1 + d2 * d2), 1e-9)
    u = np.array([d0 / dist, d1 / dist, d2 / dist])
    for row in range(2):
        e[row] = R[0, row] * u[0] + R[1, row] * u[1] + R[2, row] * u[2]
    lever = np.empty(3)
    for k in range(2):
        a = axes[k]
        for i in range(3):
            lever[i] = c[i] - anchors[k, i]
        # dc = a x lever; du = -(dc - (u . dc) u) / dist, so axis . du = -(axis . dc - e_row (u . dc)) / dist
        u_dc = _cross_dot(a, lever, u)
        for row in range(2):
            axis = R[:, row]
            axis_dc = _cross_dot(a, lever, axis)
            J[row, k] = _cross_dot(a, axis, u) - (axis_dc - e[row] * u_dc) / dist


@njit(cache=True)
def least_squares_2x2(J, e):  # pragma: no cover - compiled
    """``J^+ e`` for a (2, 2) ``J``: the least-squares solution of least norm, singular
    values below ``2 eps s_max`` counted as zero (NumPy's ``lstsq``, ``rcond=None``)."""
    a, b, c, d = J[0, 0], J[0, 1], J[1, 0], J[1, 1]
    det = a * d - b * c
    frob = a * a + b * b + c * c + d * d
    s1 = np.sqrt(0.5 * (frob + np.sqrt(max(frob * frob - 4.0 * det * det, 0.0))))
    if s1 == 0.0:
        return 0.0, 0.0
    if abs(det) / s1 > 2.0 * _EPS * s1:  # s2 = |det| / s1 above the cutoff
        return (d * e[0] - b * e[1]) / det, (a * e[1] - c * e[0]) / det
    # rank one, J = s1 u v^T: J^+ e = v (u . e) / s1 = J^T e / s1^2
    return (a * e[0] + c * e[1]) / (s1 * s1), (b * e[0] + d * e[1]) / (s1 * s1)


@njit(cache=True)
def solve_head(
    q,
    point,
    lower,
    upper,
    iterations,
    source,
    body_pos,
    body_rot,
    jnt_start,
    jnt_type,
    jnt_axis,
    jnt_pos,
    jnt_qpos0,
    head,
    cam_pos,
    cam_rot,
):  # pragma: no cover - compiled
    """The Gauss-Newton solve of the module docstring from controlled joints ``q``."""
    values = np.zeros(source.shape[0])
    for j in range(source.shape[0]):
        if source[j] >= 0:
            values[j] = q[source[j]]
    h = np.empty(2)
    for k in range(2):
        h[k] = min(max(values[head[k]], lower[k]), upper[k])
    c, R, T = np.empty(3), np.empty((3, 3)), np.empty((3, 3))
    axes, anchors, e, J = np.empty((2, 3)), np.empty((2, 3)), np.empty(2), np.empty((2, 2))
    # the bodies above the first head joint's do not move with the head: their frame once
    split = 0
    while jnt_start[split + 1] <= min(head[0], head[1]):
        split += 1
    base_c, base_R = np.zeros(3), np.eye(3)
    _walk(
        values,
        0,
        split,
        body_pos,
        body_rot,
        jnt_start,
        jnt_type,
        jnt_axis,
        jnt_pos,
        jnt_qpos0,
        head,
        base_c,
        base_R,
        axes,
        anchors,
        T,
    )
    nb = body_pos.shape[0]
    for _ in range(iterations):
        values[head[0]], values[head[1]] = h[0], h[1]
        c[:] = base_c
        R[:, :] = base_R
        _walk(
            values,
            split,
            nb,
            body_pos,
            body_rot,
            jnt_start,
            jnt_type,
            jnt_axis,
            jnt_pos,
            jnt_qpos0,
            head,
            c,
            R,
            axes,
            anchors,
            T,
        )
        _add_rotated(R, cam_pos, 1.0, c)
        _multiply(R, cam_rot, T)
        error_jacobian(c, R, axes, anchors, point, e, J)
        step = least_squares_2x2(J, e)
        for k in range(2):
            h[k] = min(max(h[k] - step[k], lower[k]), upper[k])
    return h
