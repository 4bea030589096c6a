"""TaskEnv with a scripted task: the monitor sees per-step gripper commands, records, bounds."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from config_helpers import ANY_VALUES, NOTHING_VALID, TYPICAL_BAD, anything, assert_named
from hypothesis import given, settings
from hypothesis import strategies as st

from dele_wbc.actions import ChunkPrefix
from dele_wbc.controller import ControllerConfig
from dele_wbc.errors import ConfigError
from dele_wbc.realtime import AsyncExecution, LatencyModel
from dele_wbc.tasks.door.env import DOOR_TASK
from dele_wbc.tasks.stages import Stage, StageMonitor
from dele_wbc.tasks.task_env import TaskEnv

RATE = 30.0
STILL = ControllerConfig(gaze=False)  # a zero chunk then plans no motion at all (no head turn)


def closing_task():
    """The door's scene with one stage: the right gripper commanded closed."""
    stage = Stage("right close commanded", lambda bits: bool(bits[1] == 1))
    return replace(
        DOOR_TASK,
        name="closing",
        make_monitor=lambda config, overrides, robot: StageMonitor([stage], budget_s=10.0),
        monitor_state=lambda env: env.gripper_command.copy(),
    )


def test_the_monitor_sees_a_gripper_bit_that_changes_mid_chunk_at_its_step(robot):
    env = TaskEnv(
        closing_task(),
        robot=robot,
        controller_config=STILL,
        image_size=None,
        n_exec=30,
        monitor_period=0.002,
        record_steps=True,
    )
    env.reset(seed=0)
    a = np.zeros((60, 14))
    a[10:, 13] = 1.0  # the right gripper closes from action step 10
    _, reward, terminated, _, info = env.step(a)
    assert info["fault"] is None and terminated and reward == 1.0
    t_seen = info["status"].stage_times[0]
    # the bit is commanded when the trajectory reaches waypoint 11: about 11 action steps in
    # (a zero chunk is not slowed by the retimer), within the chunk, not one chunk later
    assert t_seen == pytest.approx(11 / RATE, abs=0.004)
    # the chunk stopped there (the task ended): the step records end at that time too
    steps = info["steps"]
    assert [s["gripper_command"][1] for s in steps] == [0] * 10 + [1] * (len(steps) - 10)
    assert steps[-1]["time"] <= t_seen + 1e-9


def test_step_records_follow_the_action_steps(robot):
    task = replace(closing_task(), monitor_state=lambda env: np.zeros(2, dtype=np.int8))
    env = TaskEnv(task, robot=robot, controller_config=STILL, image_size=(16, 16), n_exec=15, record_steps=True)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros((60, 14)))
    times = np.array([s["time"] for s in info["steps"]])
    assert len(times) == 15 and np.allclose(np.diff(times), 1 / RATE, atol=0.0021)
    assert set(info["steps"][0]["observation"]) == set(env.observation_space.spaces)
    assert info["latency"].keys() == {"controller_ms", "retiming_ms", "physics_ms"}


def env_arguments(robot):
    return {
        "task": closing_task(),
        "seed": None,
        "robot": robot,
        "backend": "mink",
        "controller_config": None,
        "action_spec": None,
        "horizon": 60,
        "n_exec": 30,
        "image_size": None,
        "monitor_overrides": None,
        "monitor_period": 0.01,
        "video_fps": None,
        "record_steps": False,
        "render_mode": None,
        "execution": None,
    }


ENV_ARGUMENTS = tuple(env_arguments(None))


def build_env(robot, name):
    def build(value):
        TaskEnv(**{**env_arguments(robot), name: value}).close()

    return build


@pytest.mark.parametrize("name", ENV_ARGUMENTS)
def test_every_argument_is_checked_and_named(robot, name):
    build = build_env(robot, name)
    assert assert_named(build, "TaskEnv", name, NOTHING_VALID)
    for value in TYPICAL_BAD:
        assert_named(build, "TaskEnv", name, value)


@settings(ANY_VALUES, max_examples=60)
@given(name=st.sampled_from(ENV_ARGUMENTS), value=anything())
def test_any_value_of_any_argument_is_accepted_or_a_config_error_naming_it(robot, name, value):
    assert_named(build_env(robot, name), "TaskEnv", name, value)


def test_n_exec_beyond_the_horizon_names_both():
    with pytest.raises(ConfigError, match=r"^TaskEnv\.n_exec = 30 exceeds horizon = 20$"):
        TaskEnv(closing_task(), horizon=20)


def test_asynchronous_execution_records_no_steps_and_must_fit_the_chunks(robot):
    with pytest.raises(ConfigError, match=r"^TaskEnv\.record_steps = True is for synchronous execution"):
        TaskEnv(closing_task(), robot=robot, execution=AsyncExecution(), record_steps=True)
    with pytest.raises(ConfigError, match=r"^AsyncExecution\.latency = .* more than n_exec = 15"):
        TaskEnv(closing_task(), robot=robot, n_exec=15, execution=AsyncExecution(LatencyModel(fixed_ms=600.0)))


def test_an_asynchronous_step_reports_its_join_and_the_next_prefix(robot):
    env = TaskEnv(
        closing_task(),
        robot=robot,
        controller_config=STILL,
        image_size=None,
        n_exec=15,
        execution=AsyncExecution(LatencyModel(fixed_ms=100.0)),
    )
    env.reset(seed=0)
    _, _, _, _, first = env.step(np.zeros((60, 14)))
    _, _, _, _, second = env.step(np.zeros((60, 14)))
    env.close()
    assert first["join"] is None and first["delay_steps"] == 0
    assert isinstance(first["prefix"], ChunkPrefix) and first["prefix"].delay == 3  # 100 ms at 30 Hz
    assert second["delay_steps"] == 3 and second["switch_step"] > 0
    assert second["join"].position_jump == 0.0


def test_an_execution_that_keeps_its_prefix_tells_the_policy_nothing(robot):
    """Asynchronous execution without real-time chunking: no prefix in ``info``, the same join."""
    infos = []
    for share in (True, False):
        env = TaskEnv(
            closing_task(),
            robot=robot,
            controller_config=STILL,
            image_size=None,
            n_exec=15,
            execution=AsyncExecution(LatencyModel(fixed_ms=100.0), share_prefix=share),
        )
        env.reset(seed=0)
        infos.append([env.step(np.zeros((60, 14)))[4] for _ in range(2)])
        env.close()
    shared, kept = infos
    assert isinstance(shared[0]["prefix"], ChunkPrefix) and kept[0]["prefix"] is None
    assert kept[1]["delay_steps"] == shared[1]["delay_steps"] == 3
    assert kept[1]["switch_step"] == shared[1]["switch_step"]


def test_the_chassis_starts_where_the_config_says(robot):
    env = TaskEnv(DOOR_TASK, robot=robot, image_size=None, robot_start_x=0.04, robot_start_yaw=-0.05)
    obs, _ = env.reset(seed=3)
    chassis = robot.group_index("chassis")
    expected = [0.04, env.config.robot_start_y, -0.05]
    np.testing.assert_allclose(obs["q"][chassis], expected, rtol=0, atol=4 * np.finfo(np.float64).eps)


def test_a_make_monitor_that_returns_no_monitor_is_refused(robot):
    not_a_monitor = replace(DOOR_TASK, make_monitor=lambda config, overrides, robot: object())
    with pytest.raises(ConfigError, match="not a TaskMonitor"):
        TaskEnv(not_a_monitor, robot=robot, image_size=None)


def test_render_mode_is_gymnasiums(robot):
    env = TaskEnv(DOOR_TASK, robot=robot, image_size=None, n_exec=15, render_mode="rgb_array")
    assert env.render_mode == "rgb_array" and env.metadata["render_fps"] == pytest.approx(RATE / 15)
    with pytest.raises(ConfigError, match="render_mode"):
        TaskEnv(DOOR_TASK, robot=robot, image_size=None, render_mode="human")
