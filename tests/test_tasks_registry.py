"""Every registered task, swept: seeded determinism, spaces, overrides, the expert, gymnasium's checker.

The other tests of a task cover its physics and stages; this module holds every task
to the contract of the task layer, so a task registered later is covered the day it
registers.
"""

from __future__ import annotations

import math
import subprocess
import sys
import warnings

import gymnasium
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence
from gymnasium.wrappers import OrderEnforcing, PassiveEnvChecker

from dele_wbc.actions import ActionChunk, ActionSpec
from dele_wbc.errors import ConfigError, UnknownTaskError
from dele_wbc.tasks import TASKS, expert_path, make_env, register_task, task_names
from dele_wbc.tasks.params import ranges_of
from dele_wbc.tasks.registry import gym_id, resolve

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


def test_gymnasium_ids_follow_the_task_names():
    assert gym_id("door") == "dele_wbc/Door-v0" and gym_id("add_ice") == "dele_wbc/AddIce-v0"
    for name in NAMES:
        assert gymnasium.spec(gym_id(name)).entry_point is not None
    for bad in ("Door", "add ice", "", "_door", "door-2"):
        with pytest.raises(ConfigError, match="task name"):
            register_task(bad, "dele_wbc.tasks.door.env:DoorEnv")
    with pytest.raises(ConfigError, match="factory"):
        register_task("dotted", "dele_wbc.tasks.door:env.DoorEnv")  # gymnasium reads one attribute


def test_a_gymnasium_id_taken_elsewhere_is_refused():
    gymnasium.register(id=gym_id("taken"), entry_point="dele_wbc.tasks.door.env:DoorEnv")
    try:
        with pytest.raises(ConfigError, match="gymnasium already has"):
            register_task("taken", "dele_wbc.tasks.door.env:DoorEnv")
        assert "taken" not in TASKS
    finally:
        del gymnasium.registry[gym_id("taken")]


def test_importing_the_tasks_registers_them_with_gymnasium_and_imports_no_task():
    code = (
        "import sys, gymnasium, dele_wbc.tasks as t\n"
        "print(all(t.registry.gym_id(n) in gymnasium.registry for n in t.task_names()))\n"
        "print(sorted(m for m in sys.modules if m.startswith(tuple(f'dele_wbc.tasks.{n}' for n in t.task_names()))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split("\n")[:2] == ["True", "[]"]


def _first_scalar_range(config_type):
    return next((name, r) for name, r in ranges_of(config_type).items() if not isinstance(r.low, tuple))


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_gymnasium_make_builds_the_task_with_its_overrides_and_steps_chunks(name, robot):
    field, r = _first_scalar_range(make_env(name, robot=robot, **SMALL).task.config_type)
    overrides = {**SMALL, field: r.low}
    env = gymnasium.make(gym_id(name), robot=robot, **overrides)
    # gymnasium's wrappers: order enforcing around the passive checker around the task
    assert isinstance(env, OrderEnforcing) and isinstance(env.env, PassiveEnvChecker)
    assert env.unwrapped.spec.id == gym_id(name) and env.unwrapped.task.name == name
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.step(np.zeros((60, 14)))
    obs, info = env.reset(seed=2)
    assert getattr(env.unwrapped.config, field) == r.low and env.unwrapped.n_exec == SMALL["n_exec"]
    chunk = np.zeros((60, 14))
    chunk[:, 13] = 1.0  # close the right gripper: the chunk reaches the robot through the wrappers
    first = env.step(chunk)  # the passive checker's first step: every check of a step's return
    second = env.step(chunk)
    assert first[4]["fault"] is None and second[4]["sim_time"] > first[4]["sim_time"] > 0.0
    assert list(env.unwrapped.pipeline.gripper_bits) == [0, 1]
    assert env.observation_space.contains(second[0]) and second[4]["task"] == name
    # the same task as make_env's, step for step
    direct = make_env(name, robot=robot, **overrides)
    assert data_equivalence(direct.reset(seed=2), (obs, info), exact=True)
    assert data_equivalence(direct.step(chunk)[0], first[0], exact=True)
    direct.close()
    env.close()


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_gymnasium_check_env_passes_on_the_made_env(name, robot):
    env = gymnasium.make(gym_id(name), robot=robot, **SMALL)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any other warning of the checker fails the test
        # unbounded Box warnings: q, qd and poses are measurements without a hard bound
        warnings.filterwarnings("ignore", message=".*infinity.*")
        # with a spec, the checker also makes the env in each render mode and closes a fresh one
        check_env(env.unwrapped)
    env.close()
