"""Tests of the pull handle: where its bar, posts and site go, its mass, its typed errors."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from dele_wbc.errors import ConfigError
from dele_wbc.tasks.articulated.pull_handle import PullHandleParams, add_pull_handle, handle_frame


def _leaf_with_handle(params: PullHandleParams):
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    leaf = spec.worldbody.add_body(name="leaf", pos=[1.0, 0.0, 0.0])
    leaf.add_joint(name="hinge", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
    leaf.add_geom(name="panel", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.02, 0.3, 0.5], mass=5.0)
    add_pull_handle(leaf, "h", params, pos=[-0.02, 0.2, 0.1], normal=[-1, 0, 0], axis=[0, 0, 1])
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def test_bar_stands_off_the_face_along_the_normal_with_the_site_on_its_axis():
    params = PullHandleParams(length=0.30, standoff=0.055)
    model, data = _leaf_with_handle(params)
    site = model.site("h_site").id
    # face point (0.98, 0.2, 0.1) in world; normal -x: the bar's axis at x = 0.98 - 0.055
    np.testing.assert_allclose(data.site_xpos[site], [0.925, 0.2, 0.1], atol=1e-9)
    R = data.site_xmat[site].reshape(3, 3)
    np.testing.assert_allclose(R[:, 0], [0, 0, 1], atol=1e-9)  # x along the bar
    np.testing.assert_allclose(R[:, 2], [-1, 0, 0], atol=1e-9)  # z out of the face
    bar = model.geom("h_bar").id
    assert model.geom_size[bar][0] == pytest.approx(params.radius)
    assert model.geom_size[bar][1] == pytest.approx(params.length / 2)  # capsule half length
    for name in ("bar", "post_0", "post_1"):  # all fixed to the leaf, carrying the handle's mass
        assert model.geom_bodyid[model.geom(f"h_{name}").id] == model.body("leaf").id
    assert model.body("leaf").mass[0] == pytest.approx(5.0 + params.mass)


def test_gap_behind_the_bar_fits_a_finger():
    params = PullHandleParams()
    assert params.standoff - params.radius >= 0.04  # a 12 mm pad with room to spare


def test_frame_columns_and_errors():
    R = handle_frame([-1, 0, 0], [0, 0, 2])
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    with pytest.raises(ConfigError, match="perpendicular"):
        handle_frame([1, 0, 0], [1, 0, 1])


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"length": 0.01}, "length"),
        ({"radius": 0.05}, "radius"),
        ({"standoff": 0.02}, "standoff"),
        ({"mass": 0.0}, "mass"),
        ({"post_inset": 0.2}, "post_inset"),
    ],
)
def test_bad_parameters_raise_config_error_naming_the_field(kwargs, field):
    with pytest.raises(ConfigError, match=f"PullHandleParams.{field}"):
        PullHandleParams(**kwargs)
