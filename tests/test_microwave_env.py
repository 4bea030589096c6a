"""MicrowaveEnv: the task on TaskEnv (registry, determinism, spaces, privileged info, electronics)."""

from __future__ import annotations

import numpy as np
import pytest

from dele_wbc.errors import ConfigError
from dele_wbc.tasks import TASKS, make_env
from dele_wbc.tasks.microwave.env import INSTRUCTION, MICROWAVE_TASK, MicrowaveEnv
from dele_wbc.tasks.microwave.monitor import STAGE_NAMES


@pytest.fixture(scope="module")
def env():
    env = make_env("microwave", image_size=(32, 32))
    yield env
    env.close()


def test_registered_and_described():
    assert "microwave" in TASKS
    assert MICROWAVE_TASK.instruction == INSTRUCTION == "put the popcorn in the microwave and start it"
    assert isinstance(make_env("microwave", image_size=None), MicrowaveEnv)


def test_seeded_reset_is_deterministic_and_in_its_space(env):
    obs_a, info_a = env.reset(seed=5)
    config_a = env.microwave_config
    obs_b, info_b = env.reset(seed=5)
    assert env.microwave_config == config_a
    assert np.array_equal(obs_a["q"], obs_b["q"]) and np.array_equal(obs_a["images"]["head"], obs_b["images"]["head"])
    assert np.allclose(info_a["microwave"].package_pose, info_b["microwave"].package_pose)
    assert env.observation_space.contains(obs_a)
    env.reset(seed=6)
    assert env.microwave_config != config_a


def test_info_and_stages(env):
    _, info = env.reset(seed=0)
    assert info["stage_names"] == STAGE_NAMES and info["num_stages"] == 5
    mw = info["microwave"]
    assert mw.catch_engaged and not mw.heating and not mw.package_inside
    assert info["microwave_config"] is env.config


def test_the_appliance_runs_in_the_env(env):
    """The electronics advance at every monitored step: a held-down button with the door latched starts heating."""
    env.reset(seed=0)
    rt = env.task_ids
    button = env.model.joint("microwave_button_slide").qposadr[0]
    light = rt.outputs.light
    hold = np.zeros((60, 14))
    # press the cap by its own joint for the chunk (a fixed travel of 5 mm, past the 4 mm switch)
    env.model.jnt_range[env.model.joint("microwave_button_slide").id] = [0.005, 0.006]
    _, _, terminated, _, info = env.step(hold)
    assert env.data.qpos[button] >= 0.0045
    assert info["microwave"].heating and env.model.light_active[light] == 1
    assert not terminated  # nothing inside: heating alone is not the task (stage 0)


def test_bad_overrides_raise_naming_the_field():
    with pytest.raises(ConfigError, match=r"MicrowaveConfig.package_yaw = 1.0 is outside its range"):
        MicrowaveEnv(package_yaw=1.0)
    with pytest.raises(ConfigError, match="unknown MicrowaveMonitorConfig"):
        MicrowaveEnv(monitor_overrides={"open_deg": 1.0})
