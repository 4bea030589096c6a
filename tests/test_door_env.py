"""The door environment: API, determinism, faults held safely, the expert's first stages."""

from __future__ import annotations

import numpy as np
import pytest

from dele_wbc.errors import ConfigError, UnknownTaskError
from dele_wbc.experts import DoorExpert
from dele_wbc.tasks import make_env


@pytest.fixture(scope="module")
def env():
    e = make_env("door", image_size=(32, 32), n_exec=15)
    yield e
    e.close()


def test_unknown_task_and_bad_overrides_raise(env):
    with pytest.raises(UnknownTaskError, match="unknown task 'window'"):
        make_env("window")
    with pytest.raises(ConfigError, match="handle_height"):
        make_env("door", handle_height=3.0)
    with pytest.raises(ConfigError):
        make_env("door", not_a_parameter=1.0)
    with pytest.raises(ConfigError, match="n_exec"):
        make_env("door", n_exec=0)
    with pytest.raises(ConfigError, match=r"TaskEnv.backend = 'pink' is not one of"):
        make_env("door", backend="pink")


def test_observation_has_images_state_and_instruction(env):
    obs, info = env.reset(seed=3)
    assert set(obs["images"]) == {"head", "left_wrist", "right_wrist"}
    for image in obs["images"].values():
        assert image.shape == (32, 32, 3) and image.dtype == np.uint8
        assert image.std() > 0, "a camera rendered a blank image"
    assert obs["q"].shape == (23,) and obs["ee_poses"].shape == (2, 4, 4)
    assert obs["instruction"] == "open the door"
    assert info["stage"] == 0 and not info["success"] and info["door"].latched


@pytest.mark.slow
def test_seeded_reset_is_deterministic(env):
    obs_a, info_a = env.reset(seed=5)
    obs_b, info_b = env.reset(seed=5)
    assert np.array_equal(obs_a["q"], obs_b["q"])
    assert info_a["door_config"] == info_b["door_config"]
    obs_c, info_c = env.reset(seed=6)
    assert info_a["door_config"] != info_c["door_config"]
    # the same seed gives the same expert outcome
    outcomes = []
    for _ in range(2):
        obs, info = env.reset(seed=5)
        expert = DoorExpert()
        for _ in range(4):
            obs, _, _, _, info = env.step(expert.act(obs, info))
        outcomes.append((info["stage"], obs["q"].copy(), info["door"].door_angle))
    assert outcomes[0][0] == outcomes[1][0]
    assert np.allclose(outcomes[0][1], outcomes[1][1], atol=1e-9)


def test_bad_chunk_holds_and_says_so(env):
    obs, info = env.reset(seed=0)
    q0 = obs["q"].copy()
    bad = np.full((60, 14), np.nan)
    obs, reward, terminated, truncated, info = env.step(bad)
    assert info["fault"].startswith("rejected chunk, holding:")
    assert not terminated and reward == 0.0
    # the body holds its posture; the head may turn to gaze at the hands (gaze is on)
    body = np.setdiff1d(np.arange(len(q0)), env.robot.group_index("head"))
    assert np.allclose(obs["q"][body], q0[body], atol=2e-3), "the robot held its posture"
    obs, _, _, _, info = env.step(np.zeros((60, 7)))  # wrong shape
    assert info["fault"] is not None


@pytest.mark.slow
def test_expert_reaches_stable_grasp_within_a_short_budget(env):
    obs, info = env.reset(seed=1)
    expert = DoorExpert()
    for _ in range(16):
        obs, _, terminated, truncated, info = env.step(expert.act(obs, info))
        if info["stage"] >= 2 or terminated or truncated:
            break
    assert not info["unsafe"], info["unsafe_reason"]
    assert info["stage"] >= 2, f"stage {info['stage']} after {info['sim_time']:.1f} s, phase {expert.phase}"


def test_video_frames_are_recorded_during_execution():
    env = make_env("door", image_size=None, n_exec=15, video_fps=10.0)
    try:
        obs, info = env.reset(seed=2)
        t0 = info["sim_time"]
        obs, _, _, _, info = env.step(DoorExpert().act(obs, info))
        frames = info["frames"]
        # 10 frames per simulated second of execution (at least the nominal 0.5 s: the
        # retimer may slow a chunk that starts from rest, never speed it up)
        executed = info["sim_time"] - t0
        assert executed >= 0.5 - 1e-9
        assert abs(len(frames) - 10.0 * executed) <= 1.0
        assert frames[0].dtype == np.uint8 and frames[0].shape == (240, 640, 3)
        with pytest.raises(ConfigError, match="video_fps"):
            make_env("door", video_fps=0.0)
    finally:
        env.close()


def test_steps_are_recorded_at_every_executed_action_step():
    """record_steps: one record per executed action step, in time order; step 0 is the
    chunk-start observation, each carries its commanded targets, which the chunk's own
    targets from that anchor reproduce, and a held (rejected) chunk records the hold."""
    env = make_env("door", image_size=(16, 16), n_exec=10, record_steps=True)
    obs, info = env.reset(seed=1)
    expert = DoorExpert()
    chunk = expert.act(obs, info)
    anchor = env.controller.anchor(env.sim.read_state())
    obs2, _, _, _, info2 = env.step(chunk)
    steps = info2["steps"]
    assert len(steps) == 10
    times = [s["time"] for s in steps]
    assert times[0] == pytest.approx(info["sim_time"]) and np.all(np.diff(times) > 0)
    assert np.array_equal(steps[0]["observation"]["q"], obs["q"])
    assert set(steps[3]["observation"]["images"]) == {"head", "left_wrist", "right_wrist"}
    targets = chunk.to_targets(anchor)
    for k, s in enumerate(steps):
        assert s["target_poses"].shape == (2, 4, 4)
        np.testing.assert_allclose(s["target_poses"], targets[k], atol=1e-12)
        assert np.array_equal(s["gripper_command"], chunk.gripper[k])
    # the next chunk's step 0 is the state the previous chunk ended in
    _, _, _, _, info3 = env.step(np.full((60, 14), np.nan))
    assert info3["fault"] and len(info3["steps"]) == 10
    assert np.array_equal(info3["steps"][0]["observation"]["q"], obs2["q"])
    held = info3["steps"][0]["observation"]["ee_poses"]
    np.testing.assert_allclose(info3["steps"][5]["target_poses"], held, atol=1e-9)
    env.close()


def test_closed_leaf_is_an_obstacle_for_the_body_not_the_hands(env):
    """The controller keeps chassis, torso and head off the closed leaf (a base that pushed
    the door shut with 400 N ended trials); the arms stay free to reach the lever."""
    env.reset(seed=3)
    obstacles = {o.name: o for o in env.controller.config.obstacles}
    leaf = obstacles["door_leaf_closed"]
    assert leaf.groups == ("chassis", "torso", "head")
    panel = env.model.geom("door_leaf_panel")
    assert leaf.size == pytest.approx(tuple(panel.size))
    assert all(o.groups is None for name, o in obstacles.items() if name != "door_leaf_closed")
