"""Tests of dele.data: the feature cache interface, its checks, padding masks, the dataset."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import torch
from dele.data import CACHE_FILE, ChunkDataset, FeatureCache, compute_stats, concatenate_caches
from dele.errors import DatasetError
from dele.synthetic import synthetic_cache
from float_helpers import float_tol
from policy_helpers import tiny_config


@pytest.fixture(scope="module")
def cfg():
    return tiny_config(horizon=8)


def test_save_load_round_trip(cfg, tmp_path):
    cache = synthetic_cache(cfg, episodes=2, frames=10)
    cache.save(tmp_path)
    back = FeatureCache.load(tmp_path)
    for name in (
        "text",
        "text_mask",
        "vision",
        "state",
        "actions",
        "action_mask",
        "future_index",
        "task_index",
        "episode_index",
        "success",
    ):
        a, b = getattr(cache, name), getattr(back, name)
        assert a.dtype == b.dtype and np.array_equal(a, b), name
    assert back.instructions == cache.instructions and back.meta == json.loads(json.dumps(cache.meta))


def test_dataset_items_are_normalised_and_success_only(cfg):
    cache = synthetic_cache(cfg, episodes=2, frames=10, failed=(0,))
    rows = np.flatnonzero(cache.success)
    stats = compute_stats(cache, cfg, frames=rows)
    ds = ChunkDataset(cache, stats, cfg)
    assert len(ds) == 10
    item = ds[0]
    assert item["vision"].shape == (cfg.vision_tokens, cfg.vision_dim) and item["future"].shape == item["vision"].shape
    assert item["actions"].shape == (cfg.horizon, cfg.action_dim) and item["action_mask"].dtype == torch.bool
    assert item["text"].shape == (cfg.text_tokens, cfg.text_dim) and item["state"].shape == (cfg.state_dim,)
    g = list(cfg.gripper_dims)
    assert torch.equal(item["actions"][:, g], torch.as_tensor(cache.actions[10][:, g]))
    states = torch.stack([ds[i]["state"] for i in range(len(ds))])
    # float32: mean and std rounded, a subtraction and a division per item, then a mean of 10,
    # each at the magnitude of the raw state in units of its std
    tol = float_tol(cache.state[rows] / stats.state.scale, terms=4 + len(ds), dtype=np.float32)
    assert torch.allclose(states.mean(0), torch.zeros(cfg.state_dim), atol=tol, rtol=0)
    assert len(ChunkDataset(cache, stats, cfg, success_only=False)) == 20
    with pytest.raises(DatasetError, match="no successful episode"):
        ChunkDataset(synthetic_cache(cfg, episodes=1, frames=10, failed=(0,)), stats, cfg)


def test_checks_name_the_problem(cfg, tmp_path):
    with pytest.raises(DatasetError, match="no feature cache"):
        FeatureCache.load(tmp_path)
    (tmp_path / "meta").mkdir()
    (tmp_path / "meta" / "info.json").write_text("{}")
    with pytest.raises(DatasetError, match="LeRobot dataset"):
        FeatureCache.load(tmp_path)
    cache = synthetic_cache(cfg, episodes=2, frames=10)
    with pytest.raises(DatasetError, match="model config needs"):
        cache.validate(tiny_config(horizon=9))
    # features of another encoder, even of the same size, are not the model's inputs
    with pytest.raises(DatasetError, match=f"encoded with vision_encoder '{cfg.vision_encoder}'"):
        cache.validate(dataclasses.replace(cfg, vision_encoder="another-encoder"))
    cache.future_index[3] = 15  # into the other episode
    with pytest.raises(DatasetError, match="another episode"):
        cache.validate()
    cache = synthetic_cache(cfg, episodes=1, frames=10)
    cache.actions[0, 0, cfg.gripper_dims[0]] = 0.5
    with pytest.raises(DatasetError, match="gripper"):
        cache.validate(cfg)
    (tmp_path / CACHE_FILE).write_bytes(b"junk")
    with pytest.raises(DatasetError, match="unreadable"):
        FeatureCache.load(tmp_path)


def test_concatenated_caches_keep_episodes_apart(cfg):
    a = synthetic_cache(cfg, episodes=2, frames=16, seed=0)
    b = synthetic_cache(cfg, episodes=3, frames=16, seed=1, failed=(1,))
    both = concatenate_caches([a, b])
    assert len(both) == len(a) + len(b)
    np.testing.assert_array_equal(both.vision[len(a) :], b.vision)
    np.testing.assert_array_equal(both.actions[: len(a)], a.actions)
    # five distinct episodes; every future row stays in its own episode (validate checks it too)
    assert sorted(set(both.episode_index.tolist())) == [0, 1, 2, 3, 4]
    np.testing.assert_array_equal(both.future_index[len(a) :], b.future_index + len(a))
    assert both.episode_index[both.future_index].tolist() == both.episode_index.tolist()
    # the same instruction is one task
    assert both.instructions == ("open the door",) and set(both.task_index.tolist()) == {0}
    assert both.success.tolist() == a.success.tolist() + b.success.tolist()
    assert [m["source"] for m in both.meta["sources"]] == ["synthetic", "synthetic"]


def test_caches_of_different_tasks_mix_as_tasks_each_sample_with_its_instruction(cfg):
    """A multi-task cache: one task per instruction, every row's task the one its cache had,
    and the dataset serves each sample the text features of its own task."""
    door = synthetic_cache(cfg, episodes=2, frames=16, seed=0)
    pepsi = synthetic_cache(cfg, episodes=1, frames=24, seed=1)
    pepsi.instructions = ("retrieve the blue can",)
    pepsi.text = pepsi.text + 1.0  # another sentence's features
    again = synthetic_cache(cfg, episodes=1, frames=8, seed=2)  # the door's instruction again
    mixed = concatenate_caches([door, pepsi, again])
    assert mixed.instructions == ("open the door", "retrieve the blue can")
    expected = [0] * len(door) + [1] * len(pepsi) + [0] * len(again)
    assert mixed.task_index.tolist() == expected
    np.testing.assert_array_equal(mixed.text[1], pepsi.text[0])
    dataset = ChunkDataset(mixed, compute_stats(mixed, cfg), cfg)
    for row in (0, len(door), len(door) + len(pepsi)):
        np.testing.assert_array_equal(dataset[row]["text"].numpy(), mixed.text[mixed.task_index[row]])


def test_concatenating_mismatched_caches_names_the_field(cfg):
    a = synthetic_cache(cfg, episodes=1, frames=16, seed=0)
    b = synthetic_cache(cfg, episodes=1, frames=16, seed=1)
    b.meta["delta_mode"] = "absolute"
    with pytest.raises(DatasetError, match="delta_mode"):
        concatenate_caches([a, b])
    with pytest.raises(DatasetError, match="no cache"):
        concatenate_caches([])
