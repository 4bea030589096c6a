"""Tests of dele_wbc.robot.tables: each reader names the table and field it refuses."""

from __future__ import annotations

import math

import pytest

from dele_wbc.errors import RobotDescriptionError
from dele_wbc.robot.tables import floats, geom_spec, gripper_spec, group_of, joint_spec, require

JOINT = {
    "name": "j",
    "range": [-1.0, 2.0],
    "velocity": 1.5,
    "acceleration": 4.0,
    "axis": [0, 0, 1],
    "kp": 10.0,
    "kv": 1.0,
}


def test_floats_checks_length_numbers_and_finiteness():
    assert floats([1, 2.5, "3"], 3, "t.pos") == (1.0, 2.5, 3.0)
    assert floats([1.0], None, "t.size") == (1.0,)
    with pytest.raises(RobotDescriptionError, match=r"t.pos: expected a list of 3 numbers"):
        floats([1.0, 2.0], 3, "t.pos")
    with pytest.raises(RobotDescriptionError, match=r"t.pos: expected numbers"):
        floats([1.0, "x", 2.0], 3, "t.pos")
    with pytest.raises(RobotDescriptionError, match=r"t.pos: non-finite"):
        floats([1.0, math.inf, 2.0], 3, "t.pos")


def test_require_names_the_missing_field():
    assert require({"a": 1}, "a", "[t]") == 1
    with pytest.raises(RobotDescriptionError, match=r"\[t\]: missing required field 'b'"):
        require({"a": 1}, "b", "[t]")


def test_joint_spec_defaults_and_range_checks():
    spec = joint_spec(JOINT, "body[0].joint", "torso")
    assert (spec.type, spec.range, spec.group, spec.effort) == ("hinge", (-1.0, 2.0), "torso", None)
    assert spec.armature == 0.5  # the torso's default reflected inertia
    assert joint_spec(JOINT, "w", "arm_left").armature == 0.05
    with pytest.raises(RobotDescriptionError, match=r"w: range lower 2.0 > upper -1.0"):
        joint_spec({**JOINT, "range": [2.0, -1.0]}, "w", "torso")
    with pytest.raises(RobotDescriptionError, match="must be positive"):
        joint_spec({**JOINT, "velocity": 0.0}, "w", "torso")
    with pytest.raises(RobotDescriptionError, match="'ball' is not hinge or slide"):
        joint_spec({**JOINT, "type": "ball"}, "w", "torso")


def test_geom_spec_types():
    geom = geom_spec({"name": "g", "type": "capsule", "size": [0.02], "fromto": [0, 0, 0, 0, 0, 0.1]}, "w")
    assert geom.fromto == (0.0, 0.0, 0.0, 0.0, 0.0, 0.1) and geom.pos == (0.0, 0.0, 0.0)
    with pytest.raises(RobotDescriptionError, match="'mesh' is not box, sphere or capsule"):
        geom_spec({"name": "g", "type": "mesh", "size": [1.0]}, "w")


def test_group_of_a_body_name():
    assert group_of("astribot_arm_left_link_3") == "arm_left"
    assert group_of("astribot_gripper_right_base") == "gripper_right"
    assert group_of("astribot_chassis") == "chassis"


def test_gripper_spec_refuses_a_one_sided_force_range():
    table = {
        "stroke": 0.045,
        "half_opening": 0.05,
        "pad_size": [0.006, 0.0135, 0.03],
        "pad_friction": [1.5, 0.02, 0.002],
        "finger_mass": 0.05,
        "kp": 2e4,
        "kv": 0.0,
        "forcerange": [-60.0, 60.0],
        "damping": 400.0,
        "armature": 0.25,
        "pad_solref": [0.004, 1.0],
        "pad_solimp": [0.95, 0.99, 0.001, 0.5, 2.0],
        "pad_priority": 0,
        "limit_solref": [0.01, 1.0],
        "mirror_solref": [0.01, 1.0],
        "mirror_solimp": [0.95, 0.99, 0.001, 0.5, 2.0],
        "base_pos": [0.0, -0.048, 0.0],
        "base_rpy": [1.5707963, 0.0, 0.0],
        "pad_depth": 0.102,
    }
    assert gripper_spec(table).forcerange == (-60.0, 60.0)
    with pytest.raises(RobotDescriptionError, match=r"\[gripper\]: forcerange must be \[negative, positive\]"):
        gripper_spec({**table, "forcerange": [0.0, 60.0]})
    with pytest.raises(RobotDescriptionError, match="damping must be positive"):
        gripper_spec({**table, "damping": 0.0})
    with pytest.raises(RobotDescriptionError, match=r"\[gripper\]: missing required field 'stroke'"):
        gripper_spec({k: v for k, v in table.items() if k != "stroke"})
