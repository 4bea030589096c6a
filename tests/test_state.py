"""The measured states the controller plans from: the robot's and the scene's."""

from __future__ import annotations

import numpy as np
import pytest

from dele_wbc.errors import ControllerError
from dele_wbc.state import ScenePoses


def test_scene_poses_keep_their_values_as_arrays():
    scene = ScenePoses(bodies=["leaf"], pos=[[1.0, 0.0, 0.5]], quat=[[1.0, 0.0, 0.0, 0.0]], carried={"leaf"})
    assert scene.bodies == ("leaf",) and scene.carried == frozenset({"leaf"})
    assert scene.pos.shape == (1, 3) and scene.quat.shape == (1, 4) and scene.pos.dtype == float


@pytest.mark.parametrize(
    "bodies, pos, quat, field",
    [
        (("leaf",), np.zeros((2, 3)), np.zeros((1, 4)), "pos"),
        (("leaf",), np.zeros((1, 3)), np.zeros((1, 3)), "quat"),
        (("leaf",), [[np.nan, 0.0, 0.0]], np.zeros((1, 4)), "pos"),
        (("",), np.zeros((1, 3)), np.zeros((1, 4)), "bodies"),
    ],
)
def test_bad_scene_poses_raise_a_controller_error_naming_the_field(bodies, pos, quat, field):
    with pytest.raises(ControllerError, match=f"ScenePoses.{field}"):
        ScenePoses(bodies=bodies, pos=pos, quat=quat)
