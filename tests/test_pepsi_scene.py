"""Tests of the Pepsi scene's physics: cans stay on their shelf, the door stays where it
is left, the seal draws a nearly closed door shut, and the layout the stages rely on."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from dele_wbc.tasks.pepsi import PepsiConfig, fridge_scene_spec, interior_box
from dele_wbc.tasks.pepsi.config import CAN_HALF_HEIGHT, CAN_RADIUS
from dele_wbc.tasks.pepsi.scene import CAN_NAMES, HINGE_RANGE, can_positions


def _scene(config: PepsiConfig):
    model = fridge_scene_spec(config).compile()
    return model, mujoco.MjData(model)


def _run(model, data, seconds: float) -> None:
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)


@pytest.mark.parametrize("seed", [0, 3])
def test_cans_set_on_the_shelf_stay_put_for_5_s(seed):
    config = PepsiConfig.sample(seed)
    model, data = _scene(config)
    bodies = [model.body(n).id for n in CAN_NAMES]
    mujoco.mj_forward(model, data)
    start = data.xpos[bodies].copy()
    _run(model, data, 5.0)
    drift = np.linalg.norm(data.xpos[bodies] - start, axis=1)
    assert drift.max() < 0.5e-3  # under half a millimetre in 5 s
    for b in bodies:  # still upright
        assert data.xmat[b].reshape(3, 3)[2, 2] > math.cos(math.radians(1.0))
    np.testing.assert_allclose(data.xpos[bodies][:, 2], config.shelf_height + CAN_HALF_HEIGHT, atol=1e-3)


def test_can_geometry_and_mass():
    config = PepsiConfig(can_mass=0.35)
    model, _ = _scene(config)
    for name in CAN_NAMES:
        g = model.geom(f"{name}_body").id
        assert model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER
        np.testing.assert_allclose(model.geom_size[g][:2], [CAN_RADIUS, CAN_HALF_HEIGHT])
        assert model.body(name).mass[0] == pytest.approx(0.35)
        assert model.body(name).jntnum[0] == 1 and model.jnt_type[model.body(name).jntadr[0]] == 0  # free


def test_open_door_stays_where_it_is_left():
    model, data = _scene(PepsiConfig())
    q = model.joint("pepsi_door_hinge").qposadr[0]
    data.qpos[q] = math.radians(60.0)
    _run(model, data, 2.0)
    assert data.qpos[q] == pytest.approx(math.radians(60.0), abs=1e-3)


def test_seal_draws_a_door_left_within_its_reach_onto_its_stop():
    model, data = _scene(PepsiConfig())
    q = model.joint("pepsi_door_hinge").qposadr[0]
    data.qpos[q] = math.radians(1.8)  # inside the seal's 2 degrees
    _run(model, data, 0.5)
    assert abs(data.qpos[q]) < math.radians(0.1)
    data.qpos[q] = math.radians(3.0)  # beyond it: no pull
    data.qvel[:] = 0.0
    _run(model, data, 0.5)
    assert data.qpos[q] == pytest.approx(math.radians(3.0), abs=1e-4)


def test_cans_stand_inside_the_interior_and_the_door_swings_to_its_stop():
    config = PepsiConfig.sample(5)
    lo, hi = interior_box(config)
    for name, pos in can_positions(config).items():
        assert np.all(pos - [CAN_RADIUS, CAN_RADIUS, CAN_HALF_HEIGHT] > lo), name
        assert np.all(pos + [CAN_RADIUS, CAN_RADIUS, CAN_HALF_HEIGHT] < hi), name
    model, data = _scene(config)
    q = model.joint("pepsi_door_hinge").qposadr[0]
    data.qpos[q] = HINGE_RANGE[1] - 0.05
    data.qvel[model.joint("pepsi_door_hinge").dofadr[0]] = 1.0
    _run(model, data, 1.0)
    assert data.qpos[q] <= HINGE_RANGE[1] + 0.01
    # nothing of the door touches the cabinet over its swing
    door = model.body("pepsi_door").id
    touching = [
        i
        for i in range(data.ncon)
        if door in (model.geom_bodyid[data.contact[i].geom[0]], model.geom_bodyid[data.contact[i].geom[1]])
    ]
    assert touching == []
