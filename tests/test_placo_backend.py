"""placo backend: infeasibility holds and flags, its collision model is the MJCF's pairs.

Its tracking, limits and collisions are held by ``test_controller.py`` and
``test_collision.py`` (both backends), its agreement with mink by ``test_backend.py``.
"""

from __future__ import annotations

import numpy as np
from controller_helpers import chunk

from dele_wbc.controller import WholeBodyController


def test_placo_infeasible_holds_and_flags(robot, monkeypatch, home):
    ctrl = WholeBodyController(robot, "placo")
    real = ctrl.backend.solver

    class Failing:
        dt = 0.0

        def solve(self, integrate):
            raise RuntimeError("QPError: infeasible (test)")

    monkeypatch.setattr(ctrl.backend, "solver", Failing())
    plan = ctrl.plan(chunk(4, left=(0.005, 0, 0, 0, 0, 0)), home)
    assert plan.infeasible.all() and not plan.reached.any()
    np.testing.assert_array_equal(plan.q, np.tile(robot.home, (5, 1)))
    ctrl.backend.solver = real


def test_placo_collision_model_matches_the_mjcf_pairs(robot):
    ctrl = WholeBodyController(robot, "placo")
    model = ctrl.backend.wrapper.collision_model
    kinds = {type(model.geometryObjects[p.first].geometry).__name__ for p in model.collisionPairs}
    kinds |= {type(model.geometryObjects[p.second].geometry).__name__ for p in model.collisionPairs}
    assert "Cylinder" not in kinds and "Capsule" in kinds
    assert len(model.collisionPairs) == len(ctrl.backend.guard.pairs)
