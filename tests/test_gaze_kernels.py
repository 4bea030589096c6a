"""The gaze's compiled kernels: the least-squares step against NumPy's, the solve's clip (the chain,
the error and its Jacobian are held to MuJoCo through ``HeadGaze`` in test_gaze.py)."""

from __future__ import annotations

import numpy as np
from float_helpers import float_tol

from dele_wbc.controller.gaze import HeadGaze
from dele_wbc.controller.gaze_kernels import least_squares_2x2
from dele_wbc.controller.mink_backend import controller_model


def test_least_squares_2x2_is_numpys_lstsq():
    rng = np.random.default_rng(3)
    u, v = rng.normal(size=2), rng.normal(size=2)
    for J in (rng.normal(size=(2, 2)), np.outer(u, v), np.zeros((2, 2)), np.diag([1.0, 0.0])):
        e = rng.normal(size=2)
        ref = np.linalg.lstsq(J, e, rcond=None)[0]
        got = np.array(least_squares_2x2(J, e))
        cond = 1.0 if not J.any() else np.linalg.norm(J) * np.linalg.norm(np.linalg.pinv(J))
        np.testing.assert_allclose(
            got, ref, atol=float_tol(ref, e / max(np.linalg.norm(J), 1.0), terms=8) * cond, rtol=0
        )


def test_solve_head_without_steps_is_the_start_clipped(robot):
    gaze = HeadGaze(robot, controller_model(robot), iterations=0)
    head = robot.group_index("head")
    q = robot.home.copy()
    q[head] = gaze.upper + 0.5  # past both upper limits
    np.testing.assert_array_equal(gaze.angles(q, np.array([1.0, 0.0, 1.0])), gaze.upper)
