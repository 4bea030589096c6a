"""Every registered task, swept: seeded determinism, spaces, overrides, the expert, gymnasium's checker.

The other tests of a task cover its physics and stages; this module holds every task
to the contract of the task layer, so a task registered later is covered the day it
registers.
"""

from __future__ import annotations

import math
import warnings

import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence

from dele_wbc.actions import ActionChunk, ActionSpec
from dele_wbc.errors import ConfigError, UnknownTaskError
from dele_wbc.tasks import TASKS, expert_path, make_env, register_task, task_names
from dele_wbc.tasks.params import ranges_of
from dele_wbc.tasks.registry import resolve

NAMES = task_names()
SMALL = {"image_size": (16, 16), "n_exec": 5}


@pytest.fixture(scope="module", params=NAMES)
def env(request, robot):
    env = make_env(request.param, robot=robot, **SMALL)
    yield env
    env.close()


def test_registry_lists_the_door_and_rejects_unknown_names():
    assert "door" in TASKS and NAMES[0] == "door" and list(TASKS) == list(NAMES)
    assert expert_path("door") == "dele_wbc.experts.door:DoorExpert"
    with pytest.raises(UnknownTaskError, match="available tasks"):
        make_env("laundry")
    with pytest.raises(ConfigError, match="already registered"):
        register_task("door", "dele_wbc.tasks.door.env:DoorEnv")
    with pytest.raises(ConfigError, match="factory"):
        register_task("nothing", 42)


def _scene_arrays(model: mujoco.MjModel) -> list[np.ndarray]:
    return [
        model.body_pos,
        model.body_mass,
        model.geom_size,
        model.geom_rgba,
        model.jnt_range,
        model.dof_damping,
        model.qpos0,
    ]


def test_same_seed_same_scene_and_first_observation(env):
    obs_a, info_a = env.reset(seed=7)
    arrays_a = [a.copy() for a in _scene_arrays(env.model)]
    config_a = env.config
    obs_b, info_b = env.reset(seed=7)
    assert env.config == config_a
    assert all(np.array_equal(a, b) for a, b in zip(arrays_a, _scene_arrays(env.model), strict=True))
    assert data_equivalence(obs_a, obs_b, exact=True)
    assert info_b["seed"] == 7 and info_b["stage"] == 0 and info_b["task"] == env.task.name
    env.reset(seed=8)
    assert env.config != config_a, "another seed draws another scene"


def test_spaces_match_observations(env):
    obs, info = env.reset(seed=1)
    space = env.observation_space
    assert set(space.spaces) == set(obs), "the space declares exactly the observation's keys"
    assert space.contains(obs)
    assert set(obs["images"]) == {"head", "left_wrist", "right_wrist"}
    assert obs["images"]["head"].shape == (16, 16, 3) and obs["images"]["head"].dtype == np.uint8
    assert space["instruction"].contains(obs["instruction"]) and obs["instruction"] == env.task.instruction
    obs, *_ = env.step(np.zeros((60, 14)))
    assert space.contains(obs)
    # the action space is the chunk's real bounds: per-step limits of the ActionSpec
    spec = env.action_spec
    low, high = env.action_space.low, env.action_space.high
    assert env.action_space.shape == (60, 14)
    assert np.all(high[:, [0, 1, 2, 7, 8, 9]] == spec.max_translation)
    assert np.all(high[:, [3, 4, 5, 10, 11, 12]] == spec.max_rotation)
    assert np.all(low[:, [6, 13]] == 0.0) and np.all(high[:, [6, 13]] == 1.0)
    assert np.all(low[:, :6] == -high[:, :6])


def _outside(r):
    """A value outside the range ``r`` (and not one of its accepted extras)."""
    if isinstance(r.low, tuple):
        return tuple(h + 1.0 + abs(h) for h in r.high)
    value = r.high + 1.0 + abs(r.high - r.low)
    return value if value not in r.also else value + 1.0


@pytest.mark.parametrize("name", NAMES)
def test_bad_overrides_raise_config_error_naming_the_field_and_its_range(name, robot):
    config_type = make_env(name, robot=robot, **SMALL).task.config_type
    ranges = ranges_of(config_type)
    assert ranges, f"{config_type.__name__} declares its fields with ranges"
    for field, r in ranges.items():
        with pytest.raises(ConfigError) as exc:
            make_env(name, robot=robot, **SMALL, **{field: _outside(r)})
        message = str(exc.value)
        assert f"{config_type.__name__}.{field}" in message and "range" in message, message
        assert str(r.low) in message and str(r.high) in message, message
    with pytest.raises(ConfigError, match="no_such_field"):
        make_env(name, robot=robot, **SMALL, no_such_field=1.0)
    with pytest.raises(ConfigError):
        make_env(name, robot=robot, **SMALL, monitor_overrides={"no_such_threshold": 1.0})


def test_the_experts_first_chunk_validates_in_strict_mode(env):
    path = expert_path(env.task.name)
    assert path is not None, f"task {env.task.name!r} registers no expert"
    expert = resolve(path)()
    obs, info = env.reset(seed=0)
    expert.reset(0)
    chunk = expert.act(obs, info)
    raw = chunk.to_array() if isinstance(chunk, ActionChunk) else np.asarray(chunk)
    strict = ActionSpec(on_violation="reject", strict_gripper=True)
    checked = ActionChunk.from_array(raw, strict)  # raises ActionError on any violation
    assert checked.horizon == 60 and checked.clipped == ()
    assert env.action_space.contains(raw.astype(np.float64))
    assert math.isfinite(float(np.abs(raw).sum()))


@pytest.mark.slow
def test_gymnasium_check_env_passes(env):
    with warnings.catch_warnings():
        # unbounded Box warnings: q, qd and poses are measurements without a hard bound
        warnings.filterwarnings("ignore", message=".*infinity.*")
        warnings.filterwarnings("ignore", message=".*spec.*")
        check_env(env.unwrapped)
