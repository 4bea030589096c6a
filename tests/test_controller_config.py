"""Controller config (``controller/config.py``): validation, frozen defaults, the QP solver's choice."""

from __future__ import annotations

import dataclasses

import pytest
from controller_helpers import chunk

from dele_wbc.controller import ControllerConfig, WholeBodyController
from dele_wbc.errors import ConfigError


@pytest.mark.parametrize(
    "field, value",
    [
        ("position_cost", 0.0),
        ("position_cost", -1.0),
        ("orientation_cost", float("nan")),
        ("action_rate", 0),
        ("action_rate", float("inf")),
        ("position_tolerance", -1e-3),
        ("orientation_tolerance", 0.0),
        ("collision_detection", 0.0),
        ("chassis_damping", -0.1),
        ("damping", float("nan")),
        ("collision_margin", -0.01),
        ("collision_margin", 0.1),  # not below the detection distance
        ("max_iterations", 0),
        ("max_iterations", 2.5),
        ("solver", "quadprog"),
        ("posture_cost", {"legs": 1.0}),
        ("position_cost", "1.0"),
    ],
)
def test_config_errors(field, value):
    with pytest.raises(ConfigError):
        ControllerConfig(**{field: value})


def test_config_is_frozen_and_valid_by_default():
    cfg = ControllerConfig()
    assert set(ControllerConfig.field_names()) >= {"position_cost", "collision_margin", "solver"}
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.position_cost = 2.0


def test_solver_choice_osqp_and_missing_solver(robot, home):
    import qpsolvers

    ctrl = WholeBodyController(robot, "mink", ControllerConfig(solver="osqp"))
    plan = ctrl.plan(chunk(5, left=(0.004, 0, 0, 0, 0, 0), right=(0, 0, 0.004, 0, 0, 0)), home)
    assert plan.all_reached and not plan.infeasible.any()
    if "proxqp" not in qpsolvers.available_solvers:  # not a dependency of the project
        with pytest.raises(ConfigError, match="'proxqp' is not installed"):
            ControllerConfig(solver="proxqp")
