"""IceEnv: the task on TaskEnv (registry, determinism, privileged info, obstacles, start, overrides)."""

from __future__ import annotations

import numpy as np
import pytest

from dele_wbc.controller import chassis_pose
from dele_wbc.tasks import TASKS, expert_path, make_env
from dele_wbc.tasks.ice.env import ICE_TASK, INSTRUCTION, IceEnv
from dele_wbc.tasks.ice.monitor import STAGE_NAMES
from dele_wbc.tasks.ice.scene import CUBE_COUNT, cube_name


@pytest.fixture(scope="module")
def env(robot):
    env = make_env("ice", robot=robot, image_size=(32, 32))
    yield env
    env.close()


def test_registered_and_described(robot):
    assert "ice" in TASKS and expert_path("ice") == "dele_wbc.experts.ice:IceExpert"
    assert ICE_TASK.instruction == INSTRUCTION == "add ice to the cup"
    assert isinstance(make_env("ice", robot=robot, image_size=None), IceEnv)


def test_seeded_reset_is_deterministic_and_in_its_space(env):
    obs_a, info_a = env.reset(seed=5)
    config_a = env.config
    obs_b, info_b = env.reset(seed=5)
    assert env.config == config_a and info_a["ice"] == info_b["ice"]
    assert np.array_equal(obs_a["q"], obs_b["q"]) and np.array_equal(obs_a["images"]["head"], obs_b["images"]["head"])
    assert env.observation_space.contains(obs_a)
    env.reset(seed=6)
    assert env.config != config_a


def test_info_and_stages(env):
    _, info = env.reset(seed=0)
    assert info["stage_names"] == STAGE_NAMES and info["num_stages"] == 6
    assert info["ice_config"] is env.config and info["ice"].cubes_spilled == 0


def test_the_scene_but_the_cubes_is_the_controllers_obstacles(env):
    """Counter and bin static; lid, scoop and cup moving, tracked by their bodies; the hands may
    touch the lid, the scoop's handle and the cup, not its bowl; the cubes are no obstacle."""
    env.reset(seed=4)
    names = {o.name: o for o in env.controller.config.obstacles}
    assert names["ice_counter"].body is None and not names["ice_counter"].hands_touch
    assert names["ice_bin_front"].body is None and not names["ice_bin_front"].hands_touch
    assert names["ice_lid_plate"].body == "ice_lid" and names["ice_lid_plate"].hands_touch
    assert names["ice_scoop_handle"].body == "ice_scoop" and names["ice_scoop_handle"].hands_touch
    assert names["ice_scoop_floor"].body == "ice_scoop" and not names["ice_scoop_floor"].hands_touch
    assert names["ice_cup_left"].body == "ice_cup" and names["ice_cup_left"].hands_touch
    assert not any(n.startswith("ice_cube") for n in names)
    assert set(env.controller.tracked_bodies) >= {"ice_lid", "ice_scoop", "ice_cup"}


def test_the_robot_starts_where_the_config_says(robot):
    env = make_env("ice", seed=3, robot=robot, image_size=None, robot_start_x=0.02, robot_start_yaw=0.03)
    obs, _ = env.reset()
    assert obs["q"][:3] == pytest.approx([0.02, env.config.robot_start_y, 0.03], abs=1e-3)
    assert chassis_pose(obs["q"][:3])[0, 3] == pytest.approx(0.02, abs=1e-3)
    env.close()


def test_overrides_reach_the_scene(robot):
    env = make_env("ice", seed=0, robot=robot, image_size=None, cube_size=0.022, lid_mass=0.5, counter_height=0.9)
    env.reset()
    cube = env.model.geom(cube_name(CUBE_COUNT - 1))
    assert cube.size == pytest.approx([0.011] * 3)
    assert env.model.body("ice_lid").subtreemass[0] == pytest.approx(0.5)
    assert env.model.geom("ice_counter").size[2] == pytest.approx(0.45)
    env.close()
