"""Tests of the Pepsi environment on TaskEnv: registry, observation, privileged info,
the chassis keep-out beside the door's swing, and a seeded scene."""

from __future__ import annotations

import numpy as np
import pytest

from dele_wbc.tasks import make_env
from dele_wbc.tasks.pepsi import PepsiConfig, PepsiState
from dele_wbc.tasks.pepsi.env import INSTRUCTION, KEEPOUT_LEFT, PEPSI_TASK, PepsiEnv, door_keepout


@pytest.fixture(scope="module")
def env(robot):
    env = make_env("pepsi", seed=4, robot=robot, image_size=None, n_exec=5)
    yield env
    env.close()


def test_make_env_builds_the_pepsi_task(env):
    assert isinstance(env, PepsiEnv) and env.task is PEPSI_TASK
    obs, info = env.reset(seed=4)
    assert obs["instruction"] == INSTRUCTION == "take the Pepsi can out of the fridge"
    assert env.observation_space.contains(obs)
    assert info["task"] == "pepsi" and info["num_stages"] == 5 and info["stage"] == 0
    assert isinstance(info["pepsi"], PepsiState) and info["pepsi_config"] == PepsiConfig.sample(4)
    np.testing.assert_allclose(
        obs["q"][:3], [env.config.robot_start_x, env.config.robot_start_y, env.config.robot_start_yaw], atol=1e-6
    )


def test_the_cabinet_the_door_the_cans_and_the_keepout_are_obstacles(env):
    """The cabinet static; the door, its handle and rail and the cans moving, tracked by
    their bodies; the hands may touch the door and the target can only."""
    env.reset(seed=4)
    names = {o.name: o for o in env.controller.config.obstacles}
    assert "pepsi_fridge_back" in names and "pepsi_fridge_shelf_1" in names
    assert names["pepsi_fridge_back"].body is None and not names["pepsi_fridge_back"].hands_touch
    for part in ("pepsi_door_panel", "pepsi_handle_bar", "pepsi_door_rail_bar"):
        assert names[part].body == "pepsi_door" and names[part].hands_touch
    assert names["pepsi_can_target_body"].hands_touch and not names["pepsi_can_back_body"].hands_touch
    assert set(env.controller.tracked_bodies) >= {"pepsi_door", "pepsi_can_target", "pepsi_can_back"}
    (keepout,) = door_keepout(env.model)
    assert names["pepsi_keepout"] == keepout and keepout.groups == ("chassis",)
    # its left face KEEPOUT_LEFT left of the hinge axis, clear of the chassis at its start
    assert keepout.pos[1] + keepout.size[1] == pytest.approx(env.config.hinge_y + KEEPOUT_LEFT)
    assert keepout.pos[1] + keepout.size[1] < env.config.robot_start_y - 0.27 - 0.02


def test_overrides_reach_the_scene(robot):
    env = make_env("pepsi", seed=0, robot=robot, image_size=None, seal_moment=12.5, shelf_height=0.95)
    env.reset()
    assert env.config.seal_moment == 12.5
    assert env.model.actuator("pepsi_door_seal").forcerange[0] == pytest.approx(-12.5)
    assert env.model.geom("pepsi_fridge_shelf_1").size[2] == pytest.approx(0.01)
    env.close()
