"""Tests of dele.collect.frames: the features, and step records as frames, labels and the writer's episode."""

from __future__ import annotations

import numpy as np
import pytest
from collect_helpers import HORIZON, N_STEPS, steps
from dele.collect.config import CollectError
from dele.collect.frames import EPISODE_COLUMNS, episode_arrays, episode_buffer, frame_features


def test_frame_features_shapes():
    features = frame_features(32, horizon=HORIZON)
    assert features["observation.images.head"].shape == (32, 32, 3)
    assert features["observation.state"].shape == (25,) and features["observation.velocity"].shape == (23,)
    assert features["action"].shape == (14,) and features["action_chunk"].shape == (HORIZON, 14)
    assert features["action_chunk_is_pad"].shape == (HORIZON,)
    assert features["command.ee_pose"].dtype == "float64" and features["action_chunk"].dtype == "float32"


def test_episode_arrays_frames_and_labels():
    a = episode_arrays(steps(), horizon=HORIZON)
    assert a["images_left_wrist"].shape == (N_STEPS, 8, 8, 3) and a["images_head"][4, 0, 0, 0] == 4
    assert a["q"].shape == (N_STEPS, 23) and a["targets"].shape == (N_STEPS, 2, 4, 4)
    np.testing.assert_allclose(a["sim_time"], 0.04 * np.arange(N_STEPS))
    assert a["action"].shape == (N_STEPS, HORIZON, 14)
    # frame 0 from E_0 = identity: the left x deltas step 1 cm each (incremental), the first from E_0 to T_0
    np.testing.assert_allclose(a["action"][0, :, 0], 0.01, atol=1e-12)
    np.testing.assert_array_equal(a["action"][0, :, 6], [0, 0, 0, 1])  # left gripper bit from step 3 on
    # the last frame: one real step, the rest padded
    np.testing.assert_array_equal(a["action_is_pad"][-1], [False, True, True, True])
    np.testing.assert_array_equal(a["action_is_pad"].sum(1), np.maximum(np.arange(N_STEPS) + HORIZON - N_STEPS, 0))


def test_episode_arrays_refuses_empty_or_imageless_steps():
    with pytest.raises(CollectError, match="no action step"):
        episode_arrays([])
    with pytest.raises(CollectError, match="needs an image_size"):
        episode_arrays(steps(images=False))


def test_episode_buffer_maps_the_arrays_to_the_features():
    a = episode_arrays(steps(), horizon=HORIZON)
    meta = {"instruction": "open the door", **{k: 0 for k in EPISODE_COLUMNS}, "wall_s": 1.0}
    buffer = episode_buffer(meta, a)
    assert buffer.task == "open the door" and set(buffer.meta) == set(EPISODE_COLUMNS)
    np.testing.assert_array_equal(buffer.frames["observation.state"], np.concatenate([a["q"], a["gripper"]], 1))
    assert set(buffer.frames) | set(buffer.videos) == set(frame_features(8, HORIZON))
