"""Tests of dele.synthetic: the synthetic feature cache's layout, padding and success flags."""

from __future__ import annotations

import numpy as np
import pytest
from dele.synthetic import synthetic_cache
from policy_helpers import tiny_config


@pytest.fixture(scope="module")
def cfg():
    return tiny_config(horizon=8)


def test_synthetic_cache_layout_and_padding(cfg):
    cache = synthetic_cache(cfg, episodes=2, frames=12, failed=(1,))
    assert len(cache) == 24
    cache.validate(cfg)
    # a chunk that runs past its episode's end: padded steps masked, zero deltas, last gripper bit held
    t = 12 - 3  # frame 9 of episode 0: steps 0..2 valid, 3..7 padded
    assert cache.action_mask[t].tolist() == [True] * 3 + [False] * 5
    cont = list(cfg.continuous_dims)
    assert np.all(cache.actions[t, 3:][:, cont] == 0.0)
    assert np.all(cache.actions[t, 3:][:, list(cfg.gripper_dims)] == cache.actions[11, 0][list(cfg.gripper_dims)])
    assert cache.future_index[0] == 8 and cache.future_index[t] == 11 and cache.future_index[12] == 20
    assert cache.success.tolist() == [True] * 12 + [False] * 12
