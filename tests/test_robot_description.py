"""Tests of dele_wbc.robot.description: the file read into one tree, and its cross-references checked."""

from __future__ import annotations

import pytest
from robot_helpers import DESCRIPTION, edited_description

from dele_wbc.errors import RobotDescriptionError
from dele_wbc.robot.description import parse_description


def test_the_committed_description_parses_into_one_tree():
    d = parse_description(DESCRIPTION)
    assert d.name == "astribot_s1" and d.bodies[0].name == "astribot_chassis"
    known = {b.name for b in d.bodies}
    assert all(b.parent in known for b in d.bodies[1:])
    # a gripper (base and two fingers) right after each tool link
    for side in ("left", "right"):
        i = [b.name for b in d.bodies].index(f"astribot_arm_{side}_tool_link")
        assert [b.name for b in d.bodies[i + 1 : i + 4]] == [
            f"astribot_gripper_{side}_base",
            f"astribot_gripper_{side}_finger_L",
            f"astribot_gripper_{side}_finger_R",
        ]
    assert d.home and set(d.home) <= {j.name for j in d.joints}


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ('name = "astribot_arm_left_tool_link"', 'name = "astribot_arm_left_link_7"', "duplicate body names"),
        ("astribot_torso_joint_1 = 0.45", "astribot_torso_joint_9 = 0.45", r"\[home\] names unknown joints"),
        ('body = "astribot_arm_left_tool_link"', 'body = "nowhere"', "attached to unknown body 'nowhere'"),
        ("pairs = [", 'pairs = [["wheels", "torso"], ', "collision group 'wheels' is not one of"),
    ],
)
def test_cross_references_are_checked(tmp_path, old, new, message):
    with pytest.raises(RobotDescriptionError, match=message):
        parse_description(edited_description(tmp_path, old, new))


def test_a_missing_file_is_a_typed_error(tmp_path):
    with pytest.raises(RobotDescriptionError, match="robot description not found"):
        parse_description(tmp_path / "none.toml")
