"""Plan: the controller's output record."""

from __future__ import annotations

import numpy as np

from dele_wbc.plan import Plan


def test_summary_and_properties():
    H = 4
    plan = Plan(
        joint_names=("a", "b"),
        q=np.zeros((H + 1, 2)),
        gripper=np.zeros((H, 2), dtype=np.int8),
        position_error=np.full((H, 2), 0.002),
        rotation_error=np.zeros((H, 2)),
        reached=np.array([True, True, False, True]),
        joint_limited=np.array([False, True, False, False]),
        collision_limited=np.zeros(H, bool),
        infeasible=np.zeros(H, bool),
    )
    assert plan.horizon == H and not plan.all_reached
    text = plan.summary()
    assert "H=4" in text and "max_pos_err=2.00mm" in text and "unreached=1" in text and "joint_limited=1" in text
