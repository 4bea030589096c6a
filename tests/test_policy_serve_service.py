"""Tests of dele.serve.service (and the server around it): a real checkpoint behind the loopback."""

from __future__ import annotations

import numpy as np
import pytest
from dele.checkpoint import save_checkpoint
from dele.config import DeleConfig
from dele.data import compute_stats
from dele.runner import DeleChunkPolicy
from dele.serve.server import PolicyServer
from dele.serve.service import DeleService
from dele.synthetic import synthetic_cache
from policy_helpers import randomized_model
from serve_helpers import observation

from dele_wbc.actions import ChunkPrefix
from dele_wbc.remote import RemotePolicy, ServerReplyError


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    cfg = DeleConfig(hidden=32, heads=2, depth=2, mlp_ratio=2)  # real encoders, a tiny random model
    stats = compute_stats(synthetic_cache(cfg, episodes=2, frames=8), cfg)
    return save_checkpoint(tmp_path_factory.mktemp("serve") / "ck", randomized_model(cfg, std=0.2), stats)


@pytest.fixture(scope="module")
def served(checkpoint):
    service = DeleService(DeleChunkPolicy(checkpoint))
    with PolicyServer(service, host="127.0.0.1", port=0) as server:
        yield service, server


def test_the_metadata_describes_the_checkpoint(served):
    service, server = served
    with RemotePolicy(server.url) as remote:
        meta = remote.metadata
    assert meta == service.metadata
    assert meta["action_horizon"] == 60 and meta["action_dim"] == 14 and meta["state_dim"] == 25
    assert meta["views"] == ["head", "left_wrist", "right_wrist"] and meta["rtc"]["beta"] == 1.0


def test_a_round_trip_returns_the_in_process_chunks(checkpoint, served):
    """Same checkpoint, same seed: the chunks through the server are those of in-process inference,
    chunk after chunk (the connection's sampler advances as the in-process one does)."""
    _, server = served
    local = DeleChunkPolicy(checkpoint)
    obs = [observation(1), observation(2)]
    local.reset(3)
    expected = [local.act(o, None).to_array() for o in obs]
    with RemotePolicy(server.url) as remote:
        remote.reset(3)
        got = [remote.act(o, None).to_array() for o in obs]
    for e, g in zip(expected, got, strict=True):
        np.testing.assert_array_equal(g, e)
    assert not np.array_equal(got[0], got[1])


def test_a_round_trip_with_a_prefix_returns_act_with_prefix_s_chunk(checkpoint, served):
    _, server = served
    local = DeleChunkPolicy(checkpoint)
    obs = observation(4)
    local.reset(1)
    rows = local.act(obs, None).to_array()[15:45]
    prefix = ChunkPrefix(rows, 6)
    local.reset(2)
    expected = local.act_with_prefix(obs, None, prefix).to_array()
    with RemotePolicy(server.url) as remote:
        remote.reset(2)
        got = remote.act_with_prefix(obs, None, prefix).to_array()
    np.testing.assert_array_equal(got, expected)
    np.testing.assert_array_equal(got[:6], rows[:6])


def test_bad_requests_to_the_real_policy_name_the_problem(served):
    _, server = served
    with RemotePolicy(server.url) as remote:
        obs = observation()
        obs["images"]["right_wrist"] = obs["images"]["right_wrist"][:, :, :2]
        with pytest.raises(ServerReplyError, match=r"images\['right_wrist'\] has shape \(96, 96, 2\)"):
            remote.act(obs)
        obs = observation()
        del obs["gripper"]
        with pytest.raises(ServerReplyError, match="missing key 'state'"):
            remote.act(obs)
        assert remote.act(observation()).horizon == 60


@pytest.mark.slow
def test_round_trip_overhead_measures_both_ways(checkpoint):
    from dele.serve import round_trip_overhead

    result = round_trip_overhead(checkpoint, chunks=3, warmup=1)
    assert result.chunks == 3
    assert 0 < result.policy_ms < result.remote_ms and result.in_process_ms > 0
    assert 0 < result.overhead_ms < result.remote_ms
