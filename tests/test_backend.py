"""mink and placo plan the same motion: waypoints, tool poses and forward kinematics.

Tolerances: waypoints within ``BACKEND_Q_TOL`` = 3e-3 (rad or m, per joint) and tool
poses within ``BACKEND_EE_TOL`` = 0.2 mm and ``BACKEND_ROT_TOL`` = 0.05 degree of each
other (measured on these chunks: 1.1e-3 rad where an arm joint limit is active, 5e-6
without; 0.04 mm; 0.003 degree). Both use the same objective; they differ in how joint
limits enter the QP and in the QP solver.
"""

from __future__ import annotations

import numpy as np
import pytest
from controller_helpers import BACKEND_EE_TOL, BACKEND_Q_TOL, BACKEND_ROT_TOL, BACKENDS, MOVES, chunk

from dele_wbc.actions import ActionChunk
from dele_wbc.controller.backend import pose_errors

AGREE = {
    **{name: MOVES[name] for name in ("10cm forward in 10 steps", "roll 0.2 rad, yaw -0.2 rad")},
    "mixed": dict(left=(0.003, 0.002, -0.002, 0.01, -0.01, 0.01), right=(-0.002, -0.003, 0.003, -0.01, 0.01, 0.0)),
}


@pytest.mark.parametrize("case", list(AGREE) + ["seeded random 0", "seeded random 1"])
def test_backends_agree(robot, controllers, home, full_fk, case):
    if case in AGREE:
        ch = chunk(15, **AGREE[case])
    else:
        rng = np.random.default_rng(int(case[-1]))
        a = np.zeros((20, 14))
        a[:, [0, 1, 2, 7, 8, 9]] = rng.uniform(-0.004, 0.004, 6) + rng.uniform(-1e-3, 1e-3, (20, 6))
        a[:, [3, 4, 5, 10, 11, 12]] = rng.uniform(-0.015, 0.015, 6)
        ch = ActionChunk.from_array(a)
    pm, pp = (controllers[b].plan(ch, home) for b in BACKENDS)
    assert pm.all_reached and pp.all_reached
    dq = np.abs(pm.q - pp.q)
    assert dq.max() <= BACKEND_Q_TOL, f"waypoints differ by {dq.max():.2e} at {robot.joint_names[np.argmax(dq.max(0))]}"
    for qm, qp in zip(pm.q, pp.q, strict=True):
        dp, dr = pose_errors(full_fk(qm), full_fk(qp))
        assert (dp <= BACKEND_EE_TOL).all() and (dr <= BACKEND_ROT_TOL).all()


def test_backends_agree_on_forward_kinematics(robot, controllers):
    rng = np.random.default_rng(3)
    lim = robot.limits
    lo = np.where(np.isfinite(lim.lower), lim.lower, -1.0)
    hi = np.where(np.isfinite(lim.upper), lim.upper, 1.0)
    for _ in range(5):
        q = rng.uniform(lo, hi)
        dp, dr = pose_errors(controllers["mink"].ee_poses(q), controllers["placo"].ee_poses(q))
        assert (dp < 1e-6).all() and (dr < 1e-6).all()
