"""The recessed grip: its boxes tile the leaf's edge section, the pocket is open, the site sits on the lip."""

import mujoco
import numpy as np
import pytest

from dele_wbc.errors import ConfigError
from dele_wbc.tasks.articulated.recessed_grip import RecessedGripParams, add_recessed_grip

P = RecessedGripParams()


def _leaf():
    spec = mujoco.MjSpec()
    leaf = spec.worldbody.add_body(name="leaf")
    leaf.add_joint(name="hinge", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
    names = add_recessed_grip(leaf, "g", [0.0, 0.0, 0.0], np.eye(3), -0.13, 0.13, P, density=1000.0)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data, names


def test_boxes_and_mass():
    model, data, names = _leaf()
    assert names == ("g_lip", "g_back", "g_above", "g_below")
    volume = P.thickness * 0.26 * P.width - P.pocket_depth * P.pocket_width * P.pocket_height
    assert model.body("leaf").mass[0] == pytest.approx(1000.0 * volume)


def test_pocket_is_open_and_the_site_is_on_the_lip():
    model, data, _ = _leaf()
    inside_pocket = np.array([P.pocket_depth / 2, P.lip_width + P.pocket_width / 2, 0.0])
    for g in range(model.ngeom):
        local = (inside_pocket - data.geom_xpos[g]) @ data.geom_xmat[g].reshape(3, 3)
        assert np.any(np.abs(local) > model.geom_size[g])  # no box covers the pocket
    site = data.site("g_site").xpos
    assert site == pytest.approx([P.grasp_depth, P.lip_width / 2, 0.0])
    lip = model.geom("g_lip")
    assert 2 * lip.size[1] == pytest.approx(P.lip_width)
    assert 2 * lip.size[0] == pytest.approx(P.thickness)  # the pads squeeze the full depth


def test_bad_dimensions_raise():
    with pytest.raises(ConfigError, match="pocket_depth"):
        RecessedGripParams(pocket_depth=0.05)
    spec = mujoco.MjSpec()
    with pytest.raises(ConfigError, match="pocket"):
        add_recessed_grip(spec.worldbody.add_body(), "g", [0, 0, 0], np.eye(3), -0.05, 0.05, P, 1000.0)
