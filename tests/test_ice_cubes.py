"""``dele_wbc.tasks.ice.cubes``: the ice cubes' shape and bodies."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from dele_wbc.tasks.ice.config import IceConfig
from dele_wbc.tasks.ice.cubes import CUBE_CHAMFER, CUBE_COUNT, ICE_DENSITY, cube_name, cube_vertices
from dele_wbc.tasks.ice.scene import ice_scene_spec


def test_a_cube_is_its_edge_with_every_edge_chamfered():
    s = 0.025
    v = cube_vertices(s)
    assert v.shape == (24, 3)
    cut = s / 2 - CUBE_CHAMFER * s
    for vertex in np.abs(v):  # one coordinate on a face, the other two at the chamfer
        assert sorted(vertex.tolist()) == pytest.approx([cut, cut, s / 2], abs=4 * np.finfo(float).eps)
    model = ice_scene_spec(IceConfig()).compile()
    geom = model.geom(cube_name(0))
    assert geom.type == mujoco.mjtGeom.mjGEOM_MESH
    assert model.body(cube_name(0)).mass == pytest.approx(ICE_DENSITY * 0.025**3)
    assert sum(model.body(cube_name(i)).jntnum for i in range(CUBE_COUNT)) == CUBE_COUNT  # each free
