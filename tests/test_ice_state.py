"""The add-ice state reader on posed scenes: cube counts, lid stop, cup tilt and fall, the missing element."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from dele_wbc.tasks import make_env
from dele_wbc.tasks.ice.scene import BOWL_WALL, CUP_INNER, LID_STOP, cube_name
from dele_wbc.tasks.ice.state import IceModelError, ice_ids, ice_state


@pytest.fixture(scope="module")
def env(robot):
    env = make_env("ice", robot=robot, image_size=None)
    yield env
    env.close()


@pytest.fixture
def scene(env):
    env.reset(seed=2)
    return env.model, env.data, env.task_ids, env.config


def _place(model, data, body: str, position, quat=(1.0, 0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.0)) -> None:
    joint = model.body_jntadr[model.body(body).id]
    a, v = model.jnt_qposadr[joint], model.jnt_dofadr[joint]
    data.qpos[a : a + 3] = position
    data.qpos[a + 3 : a + 7] = quat
    data.qvel[v : v + 6] = [*velocity, 0.0, 0.0, 0.0]


def test_the_start_holds_nothing_and_lies_at_rest(scene):
    model, data, ids, _ = scene
    s = ice_state(model, data, ids)
    assert s.lid_angle == 0.0 and s.lid_stop_torque == 0.0 and not s.lid_touched
    assert s.scoop_on_counter and not s.scoop_lifted and s.scoop_offset < 1e-3 and s.scoop_tilt < 1e-3
    assert s.scoop_held == (False, False) and s.cup_held == (False, False) and not s.cup_lifted
    assert (s.cubes_in_bowl, s.cubes_in_cup, s.cubes_spilled) == (0, 0, 0)
    assert s == ice_state(model, data, ids)  # by value
    assert len(ids.safety.objects) == 2, "the scoop and the cup are the shared rules' free objects, not the cubes"


def test_cubes_in_the_bowl_count_only_above_the_bins_rim(scene):
    model, data, ids, config = scene
    scoop = model.body("ice_scoop").id
    s = config.cube_size
    for lift, expected in ((0.0, 0), (0.25, 2)):
        _place(model, data, "ice_scoop", data.xpos[scoop] + [0.0, 0.0, lift] if lift else data.xpos[scoop])
        mujoco.mj_forward(model, data)
        o = data.xpos[scoop].copy()
        for k, dx in enumerate((-0.02, 0.02)):
            _place(model, data, cube_name(k), o + [dx, 0.0, BOWL_WALL + s / 2 + 0.001])
        mujoco.mj_forward(model, data)
        assert ice_state(model, data, ids).cubes_in_bowl == expected, lift
    assert ice_state(model, data, ids).scoop_lifted and not ice_state(model, data, ids).scoop_on_counter


def test_cubes_in_the_cup_on_the_counter_and_on_the_floor(scene):
    model, data, ids, config = scene
    cup = data.xpos[model.body("ice_cup").id].copy()
    s = config.cube_size
    _place(model, data, cube_name(0), cup + [0.0, 0.0, CUP_INNER[1] + s / 2 + 0.001])
    _place(model, data, cube_name(1), cup + [0.0, 0.0, CUP_INNER[1] + 1.5 * s + 0.002])
    _place(model, data, cube_name(2), cup + [0.0, -0.12, s / 2])  # on the counter, beside the cup
    _place(model, data, cube_name(3), [0.3, 0.3, s / 2])  # on the floor
    mujoco.mj_forward(model, data)
    state = ice_state(model, data, ids)
    assert (state.cubes_in_cup, state.cubes_spilled) == (2, 2)
    # tipped on its side, the cup's cubes are outside its volume (and lying low: spilled)
    _place(model, data, "ice_cup", cup + [0.0, 0.0, 0.036], quat=(math.cos(math.pi / 4), math.sin(math.pi / 4), 0, 0))
    mujoco.mj_forward(model, data)
    state = ice_state(model, data, ids)
    assert state.cubes_in_cup == 0 and state.cup_tilt == pytest.approx(math.pi / 2)


def test_the_cups_fall_speed(scene):
    model, data, ids, _ = scene
    cup = data.xpos[model.body("ice_cup").id].copy()
    _place(model, data, "ice_cup", cup + [0.0, 0.0, 0.2], velocity=(0.0, 0.0, -1.5))
    mujoco.mj_forward(model, data)
    state = ice_state(model, data, ids)
    assert state.cup_fall_speed == pytest.approx(1.5) and state.cup_lifted
    _place(model, data, "ice_cup", cup + [0.0, 0.0, 0.2], velocity=(0.0, 0.0, 1.0))
    mujoco.mj_forward(model, data)
    assert ice_state(model, data, ids).cup_fall_speed == 0.0


def test_the_lids_open_stop_bears_what_pushes_it(scene):
    model, data, ids, _ = scene
    hinge = model.joint("ice_lid_hinge")
    data.qpos[hinge.qposadr[0]] = LID_STOP - 0.01

    def settle():
        for _ in range(250):  # 0.5 s onto the stop
            mujoco.mj_step(model, data)

    settle()
    resting = ice_state(model, data, ids).lid_stop_torque
    assert 0.0 < resting < 0.5  # the open lid's own weight on its stop [N m]
    data.qfrc_applied[hinge.dofadr[0]] = 3.0  # a hand pushing it further open with 3 N m
    settle()
    pushed = ice_state(model, data, ids).lid_stop_torque
    data.qfrc_applied[:] = 0.0
    assert pushed == pytest.approx(resting + 3.0, rel=0.05)
    data.qpos[hinge.qposadr[0]] = 0.0
    mujoco.mj_forward(model, data)
    assert ice_state(model, data, ids).lid_stop_torque == 0.0  # the shut stop carries the lid: not counted


def test_a_model_without_the_scene_is_refused(robot):
    from dele_wbc.tasks.ice.config import IceConfig

    model = robot.build_mujoco_spec().compile()
    with pytest.raises(IceModelError, match="ice_lid_hinge"):
        ice_ids(model, robot, IceConfig())


def test_the_state_moves_with_the_physics(scene):
    """One step of the scene after a reset changes nothing the stages read."""
    model, data, ids, _ = scene
    before = ice_state(model, data, ids)
    for _ in range(50):
        mujoco.mj_step(model, data)
    after = ice_state(model, data, ids)
    assert after.cubes_spilled == before.cubes_spilled == 0 and after.scoop_offset < 1e-3
    assert np.allclose(after.cup_pose, before.cup_pose, atol=1e-3)
