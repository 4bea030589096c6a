"""JointLimits: validation and subsets."""

from __future__ import annotations

import numpy as np
import pytest

from dele_wbc.errors import RobotDescriptionError
from dele_wbc.limits import JointLimits


def _limits():
    return JointLimits(
        names=("a", "b", "c"), lower=[-1, -np.inf, 0], upper=[1, np.inf, 2], velocity=[1, 2, 3], acceleration=[4, 5, 6]
    )


def test_subset_reorders():
    sub = _limits().subset(["c", "a"])
    assert sub.names == ("c", "a")
    assert list(sub.velocity) == [3, 1] and list(sub.lower) == [0, -1]
    with pytest.raises(RobotDescriptionError, match="unknown joints"):
        _limits().subset(["z"])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"lower": [0, 0]}, "shape"),
        ({"lower": [2, 0, 0]}, "lower > upper"),
        ({"velocity": [1, 0, 1]}, "positive"),
        ({"acceleration": [1, 1, -1]}, "positive"),
    ],
)
def test_malformed_limits_raise(kwargs, message):
    base = dict(names=("a", "b", "c"), lower=[-1, -1, -1], upper=[1, 1, 1], velocity=[1, 1, 1], acceleration=[1, 1, 1])
    base.update(kwargs)
    with pytest.raises(RobotDescriptionError, match=message):
        JointLimits(**base)


def test_robot_limits_cover_the_controlled_joints(robot):
    assert robot.limits.names == robot.joint_names
    chassis = robot.group_index("chassis")
    assert np.all(np.isinf(robot.limits.lower[chassis]))
