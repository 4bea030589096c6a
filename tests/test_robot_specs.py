"""Tests of dele_wbc.robot.specs: the records' lookups and the gripper's derived figures."""

from __future__ import annotations

import pytest
from robot_helpers import DESCRIPTION

from dele_wbc.errors import RobotDescriptionError
from dele_wbc.robot.description import parse_description


@pytest.fixture(scope="module")
def description():
    return parse_description(DESCRIPTION)


def test_body_lookup_and_its_error(description):
    assert description.body("astribot_torso_link_1").parent == "astribot_torso_base"
    with pytest.raises(RobotDescriptionError, match="no body named 'nowhere'"):
        description.body("nowhere")


def test_joints_in_tree_order(description):
    names = [j.name for j in description.joints]
    assert names[:3] == list(description.chassis_joints)
    assert len(names) == len(set(names)) == 23 + 4  # the 23 controlled joints and two fingers per hand
    assert [j.name for b in description.bodies for j in b.joints] == names


def test_gripper_speed_and_force_from_its_drive(description):
    g = description.gripper
    # forcerange 60 N over two fingers' damping of 400 N s/m each: 0.075 m/s; half the stall force per pad
    assert g.velocity == pytest.approx(60.0 / (2 * 400.0)) == pytest.approx(0.075)
    assert g.grip_force == pytest.approx(30.0)
    assert g.finger_joints("left") == ("astribot_gripper_left_joint_L1", "astribot_gripper_left_joint_R1")
