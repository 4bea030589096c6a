"""Controller config (``controller/config.py``): validation, frozen defaults, the QP solver's choice."""

from __future__ import annotations

import dataclasses

import pytest
from config_helpers import ANY_VALUES, NOTHING_VALID, TYPICAL_BAD, anything, assert_named
from controller_helpers import chunk
from hypothesis import given
from hypothesis import strategies as st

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


FIELDS = ControllerConfig.field_names()


def build(name):
    return lambda value: ControllerConfig(**{name: value})


@pytest.mark.parametrize("name", FIELDS)
def test_every_field_is_checked_and_named(name):
    assert assert_named(build(name), "ControllerConfig", name, NOTHING_VALID)
    for value in TYPICAL_BAD:
        assert_named(build(name), "ControllerConfig", name, value)


@ANY_VALUES
@given(name=st.sampled_from(FIELDS), value=anything())
def test_any_value_of_any_field_is_accepted_or_a_config_error_naming_it(name, value):
    assert_named(build(name), "ControllerConfig", name, value)


def test_messages_name_the_field_the_value_and_the_range():
    with pytest.raises(ConfigError, match=r"^ControllerConfig\.position_cost = 'x' is not a number$"):
        ControllerConfig(position_cost="x")
    with pytest.raises(ConfigError, match=r"^ControllerConfig\.max_iterations = 0 is outside its range \[1, inf\)$"):
        ControllerConfig(max_iterations=0)
    with pytest.raises(ConfigError, match=r"ControllerConfig\.posture_cost = \{'legs': 1\.0\} has keys \['legs'\]"):
        ControllerConfig(posture_cost={"legs": 1.0})
    with pytest.raises(
        ConfigError, match=r"^ControllerConfig\.collision_detection = 0\.08 must exceed collision_margin"
    ):
        ControllerConfig(collision_margin=0.1)


def test_groups_are_the_robot_models_and_numbers_keep_their_values():
    from dele_wbc.robot.model import CONTROLLED_GROUPS

    cfg = ControllerConfig()
    assert cfg.obstacle_groups == CONTROLLED_GROUPS == ("chassis", "torso", "head", "arm_left", "arm_right")
    assert cfg.posture_cost == {"chassis": 0.0, "torso": 0.05, "head": 0.05, "arm_left": 0.005, "arm_right": 0.005}
    given_ints = ControllerConfig(position_cost=2, action_rate=30, posture_cost={"torso": 1}, obstacle_groups=["head"])
    assert type(given_ints.position_cost) is float and given_ints.position_cost == 2.0
    assert given_ints.action_rate == 30.0 and given_ints.posture_cost == {"torso": 1.0}
    assert given_ints.obstacle_groups == ("head",)
