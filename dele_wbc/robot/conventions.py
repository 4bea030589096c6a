"""What the MJCF and URDF writers share, so the two files agree digit for digit.

- Numbers as text: a whole number with one decimal (``1.0``), any other with
  ``repr`` (the shortest string that reads back to the same float), so a value
  round-trips exactly through either file.
- Angles: ``rpy`` is URDF's fixed-axis roll, pitch, yaw,
  R = Rz(yaw) Ry(pitch) Rx(roll); MJCF gets the same rotation as a wxyz
  quaternion, computed in closed form.
- Body order: children by name, the order pinocchio's URDF parser visits them,
  so both files list joints in the same order.
"""

from __future__ import annotations

import math

import numpy as np

from .description import BodySpec, Description

__all__ = ["child_bodies", "matrix_to_rpy", "num", "rpy_to_matrix", "rpy_to_quat", "vec"]


def num(x: float) -> str:
    return repr(float(x)) if x != int(x) or abs(x) >= 1e16 else f"{float(x):.1f}"


def vec(values) -> str:
    return " ".join(num(v) for v in values)


def rpy_to_matrix(rpy) -> np.ndarray:
    """R = Rz(yaw) @ Ry(pitch) @ Rx(roll) (URDF's fixed-axis convention)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rpy_to_quat(rpy) -> np.ndarray:
    """wxyz quaternion of rpy_to_matrix(rpy), computed in closed form (no round trip)."""
    r, p, y = (0.5 * a for a in rpy)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def matrix_to_rpy(R: np.ndarray) -> tuple[float, float, float]:
    """The inverse of rpy_to_matrix, with pitch in [-pi/2, pi/2]."""
    pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    roll = math.atan2(R[2, 1], R[2, 2])
    yaw = math.atan2(R[1, 0], R[0, 0])
    return roll, pitch, yaw


def child_bodies(desc: Description) -> dict[str | None, list[BodySpec]]:
    """Parent name (None: the root) -> its child bodies, sorted by name."""
    out: dict[str | None, list[BodySpec]] = {}
    for body in desc.bodies:
        out.setdefault(body.parent, []).append(body)
    # pinocchio's URDF parser visits children by name; both files follow that order
    return {k: sorted(v, key=lambda b: b.name) for k, v in out.items()}
