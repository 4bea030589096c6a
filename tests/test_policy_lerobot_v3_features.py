"""Tests of dele.lerobot_v3.features: the kept frames, the future frame at t + H, the feature cache for training."""

from __future__ import annotations

import numpy as np
import pytest
from dele.data import ChunkDataset, compute_stats
from dele.errors import DatasetError
from dele.lerobot_v3 import feature_cache, training_rows
from float_helpers import float_tol
from lerobot_helpers import CAMS, H, three_episodes
from policy_helpers import tiny_config


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    return three_episodes(tmp_path_factory.mktemp("v3") / "ds")


def test_training_rows_keep_the_future_frame():
    frames, future = training_rows([10, 4], stride=3, horizon=6)
    # episode 0: frames 0 3 6 9; episode 1 (offset 10): 0 3
    assert frames.tolist() == [0, 3, 6, 9, 10, 13]
    kept = frames[future]
    assert kept.tolist() == [6, 9, 9, 9, 13, 13], "t + H, clamped to the episode's last frame"
    with pytest.raises(DatasetError, match="divisor"):
        training_rows([10], stride=4, horizon=6)


def test_feature_cache_feeds_the_training_dataset(written):
    _, ds = written
    cfg = tiny_config(horizon=H, vision_grid=(1, 1), vision_dim=4, text_dim=5, text_tokens=1, state_dim=25)

    def encode_views(images):  # (B, V, h, w, 3) -> (B, V, 4): the mean colour and a brightness
        x = images.astype(np.float32) / 255.0
        rgb = x.mean(axis=(2, 3))
        return np.concatenate([rgb, rgb.mean(-1, keepdims=True)], axis=-1)

    def encode_text(texts):
        return np.ones((len(texts), 1, 5), np.float32) * np.arange(len(texts))[:, None, None], np.ones(
            (len(texts), 1), bool
        )

    cache = feature_cache(ds, cfg, stride=2, encode_views=encode_views, encode_text=encode_text, progress=False)
    cache.validate(cfg)
    assert sorted(set(cache.episode_index.tolist())) == [0, 2], "successful episodes only by default"
    assert len(cache) == 7 + 6, "frames 0 2 .. 12 of 13, then 0 2 .. 10 of 11"
    frames = ds.frames([0, 2])
    rows, _ = training_rows([13, 11], 2, H)
    assert np.array_equal(cache.actions, frames["action"][rows])
    assert np.array_equal(cache.action_mask, ~frames["action_is_pad"][rows])
    assert np.array_equal(cache.state, frames["observation.state"][rows])
    head = ds.video(CAMS[0], 0)
    colour = head[2].mean(axis=(0, 1)) / 255.0
    # a float32 mean over h * w pixels and a division, then one rounding to the cache's float16
    pixels = head.shape[1] * head.shape[2]
    tol = float_tol(colour, terms=pixels + 1, dtype=np.float32) + float_tol(colour, dtype=cache.vision.dtype)
    np.testing.assert_allclose(cache.vision[1, 0, :3], colour, atol=tol, rtol=0)
    assert cache.future_index[0] == 3, "frame 0's future is frame 6 (row 3)"
    assert cache.meta["delta_mode"] == "incremental" and cache.meta["stride"] == 2
    data = ChunkDataset(cache, compute_stats(cache, cfg), cfg)
    item = data[0]
    assert item["actions"].shape == (H, 14) and item["future"].shape == (3, 4)
    with pytest.raises(DatasetError, match="H = 6"):
        feature_cache(ds, tiny_config(horizon=8), encode_views=encode_views, encode_text=encode_text, progress=False)


def test_the_label_is_action_chunk_or_in_an_older_dataset_action():
    from types import SimpleNamespace

    from dele.lerobot_v3 import Feature
    from dele.lerobot_v3.features import label_features

    chunk, pad, step = Feature("float32", (H, 14)), Feature("bool", (H,)), Feature("float32", (14,))
    new = SimpleNamespace(root="new", features={"action": step, "action_chunk": chunk, "action_chunk_is_pad": pad})
    old = SimpleNamespace(root="old", features={"action": chunk, "action_is_pad": pad})
    assert label_features(new) == ("action_chunk", "action_chunk_is_pad")
    assert label_features(old) == ("action", "action_is_pad")
    with pytest.raises(DatasetError, match="none: no label chunk"):
        label_features(SimpleNamespace(root="none", features={"action": step}))
