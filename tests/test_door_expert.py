"""The scripted door expert: bounded-speed paths and valid chunks through the policy interface."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from dele_wbc.actions import ActionChunk, ActionSpec
from dele_wbc.experts import DoorExpert
from dele_wbc.experts.motion import path_towards
from dele_wbc.tasks import make_env


def _pose(p, rotvec=(0.0, 0.0, 0.0)):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    T[:3, 3] = p
    return T


def test_path_respects_speed_and_ends_on_the_goal():
    start, goal = _pose([0.4, -0.2, 0.9]), _pose([0.7, -0.3, 1.0], (0.0, 0.0, 0.6))
    path = path_towards(start, goal, 60, 30.0, speed=0.25, angular_speed=0.8)
    steps = np.diff(np.concatenate([start[None, :3, 3], path[:, :3, 3]]), axis=0)
    # the cubic ease peaks at 1.5x the mean speed
    assert np.linalg.norm(steps, axis=1).max() * 30.0 <= 1.5 * 0.25 + 1e-9
    assert np.allclose(path[-1], goal, atol=1e-9)
    # already there: the path rests on the goal
    assert np.allclose(path_towards(goal, goal, 10, 30.0, 0.25, 0.8), goal)


@pytest.mark.slow
def test_expert_chunks_pass_the_strict_action_interface():
    env = make_env("door", image_size=None, n_exec=15)
    obs, info = env.reset(seed=4)
    expert = DoorExpert()
    phases = []
    for _ in range(10):
        chunk = expert.act(obs, info)
        assert isinstance(chunk, ActionChunk) and chunk.horizon == 60
        assert not chunk.violations(), chunk.violations()
        # the same numbers survive the strict validator a learned policy's output goes through
        ActionChunk.from_array(chunk.to_array(), ActionSpec())
        phases.append(expert.phase)
        obs, _, _, _, info = env.step(chunk)
    assert phases[0] == "reach" and "grasp" in phases, phases
    env.close()


def test_reset_restarts_the_script():
    expert = DoorExpert()
    expert.phase = "hold"
    expert.reset(3)
    assert expert.phase == "reach"


@pytest.mark.parametrize("field", ["speed", "open_angle"])
def test_config_is_frozen(field):
    with pytest.raises(AttributeError):
        setattr(DoorExpert().config, field, 1.0)


@pytest.mark.slow
@pytest.mark.parametrize("offset", [(-0.05, 0.0, 0.0), (0.0, 0.0, 0.05)])
def test_a_missed_first_grasp_is_tried_again_and_the_door_opens(offset):
    """Shallow: the fingers close on air; high: the open fingers land on the lever and the approach stalls."""
    from dele_wbc.experts import DoorExpertConfig

    env = make_env("door", image_size=None, n_exec=15)
    obs, info = env.reset(seed=10001)
    expert = DoorExpert(DoorExpertConfig(first_grasp_offset=offset))
    rehearsed, phases = [], []
    for _ in range(80):
        chunk = expert.act(obs, info)
        rehearsed.append(expert.rehearsing)
        phases.append((expert.phase, expert.attempts))
        obs, _, terminated, truncated, info = env.step(chunk)
        if terminated or truncated:
            break
    env.close()
    assert info["success"], phases
    assert expert.attempts == 2 and ("reach", 1) in phases[phases.index(("approach", 1)) :], phases
    assert any(rehearsed) and not any(rehearsed[phases.index(("approach", 2)) :])
