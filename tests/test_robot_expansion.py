"""Tests of dele_wbc.robot.expansion: the chassis and the grippers as bodies, with their numbers."""

from __future__ import annotations

import math

import pytest
from robot_helpers import DESCRIPTION

from dele_wbc.errors import RobotDescriptionError
from dele_wbc.robot.description import parse_description
from dele_wbc.robot.expansion import chassis_body, gripper_bodies

CHASSIS = {
    "joints": ["x", "y", "yaw"],
    "velocity": [0.6, 0.6, 1.0],
    "acceleration": [1.0, 1.0, 2.0],
    "kp": [1.0, 1.0, 1.0],
    "kv": [0.1, 0.1, 0.1],
    "effort": [600.0, 600.0, 150.0],
    "mass": 80.0,
    "com": [0.0, 0.0, 0.2],
    "diaginertia": [3.0, 4.0, 5.0],
    "collision_box": {"size": [0.3, 0.3, 0.2], "pos": [0.0, 0.0, 0.2]},
}


def test_chassis_is_a_planar_root_body():
    body, names = chassis_body(CHASSIS)
    assert names == ("x", "y", "yaw") and body.parent is None
    assert [(j.type, j.axis) for j in body.joints] == [
        ("slide", (1.0, 0.0, 0.0)),
        ("slide", (0.0, 1.0, 0.0)),
        ("hinge", (0.0, 0.0, 1.0)),
    ]
    assert all(j.range == (-math.inf, math.inf) for j in body.joints)
    assert body.inertia == (3.0, 4.0, 5.0, 0.0, 0.0, 0.0) and body.geoms[0].size == (0.3, 0.3, 0.2)
    with pytest.raises(RobotDescriptionError, match="effort .* must be positive"):
        chassis_body({**CHASSIS, "effort": [600.0, 0.0, 150.0]})
    with pytest.raises(RobotDescriptionError, match="three joints"):
        chassis_body({**CHASSIS, "joints": ["x", "y"]})


def test_gripper_fingers_mirror_each_other():
    gripper = parse_description(DESCRIPTION).gripper
    base, left, right = gripper_bodies(gripper, "left")
    assert base.parent == "astribot_arm_left_tool_link" and base.joints == ()
    t, w, length = gripper.pad_size
    offset = gripper.half_opening + t  # 0.05 + 0.006: pad centre to gripper centre when open
    assert left.pos == pytest.approx((offset, 0.0, gripper.pad_depth))
    assert right.pos == pytest.approx((-offset, 0.0, gripper.pad_depth))
    assert left.joints[0].axis == (-1.0, 0.0, 0.0) and right.joints[0].axis == (1.0, 0.0, 0.0)  # both close inwards
    assert left.joints[0].range == (0.0, gripper.stroke) and left.joints[0].velocity == gripper.velocity
    m = gripper.finger_mass
    assert left.inertia[:3] == pytest.approx(
        (m / 3 * (w**2 + length**2), m / 3 * (t**2 + length**2), m / 3 * (t**2 + w**2))
    )
    assert left.geoms[0].name == "astribot_gripper_left_pad_L" and left.geoms[0].size == gripper.pad_size
