"""Tests of dele_wbc.remote.client: RemotePolicy against a server on the loopback (a stand-in service)."""

from __future__ import annotations

import socket

import numpy as np
import pytest
from dele.serve.server import PolicyServer
from serve_helpers import FakeService, observation

from dele_wbc.actions import ActionChunk, ChunkPrefix
from dele_wbc.errors import ConfigError
from dele_wbc.eval.protocol import ChunkPolicy, PrefixChunkPolicy
from dele_wbc.remote import RemotePolicy, ServerReplyError, ServerUnavailableError, server_healthy


@pytest.fixture
def server():
    with PolicyServer(FakeService(), host="127.0.0.1", port=0) as running:
        yield running


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_chunk_policy_with_the_server_s_metadata(server):
    with RemotePolicy(server.url) as policy:
        assert isinstance(policy, ChunkPolicy) and isinstance(policy, PrefixChunkPolicy)
        assert policy.privileged is False and policy.name == "remote[fake]"
        assert policy.metadata["accepts_seed"] is True
        chunk = policy.act(observation(), {"privileged": "never sent"})
        assert isinstance(chunk, ActionChunk) and chunk.horizon == 60
        assert set(policy.last_reply) >= {"policy_timing", "server_timing", "client_round_trip_ms"}


def test_reset_sends_the_seed_with_the_next_request_only(server):
    with RemotePolicy(server.url) as policy:
        policy.reset(9)
        first = policy.act(observation()).to_array()
        second = policy.act(observation()).to_array()
    assert first[0, :2].tolist() == [0.009, 0.001]
    assert second[0, :2].tolist() == [0.009, 0.002]  # the session kept its seed; no reseed


def test_act_with_prefix_sends_it_and_runs_it_during_the_delay(server):
    rows = np.zeros((20, 14))
    rows[:, 2] = 0.01
    with RemotePolicy(server.url) as policy:
        chunk = policy.act_with_prefix(observation(), None, ChunkPrefix(rows, 5)).to_array()
    np.testing.assert_array_equal(chunk[:5], rows[:5])
    assert np.all(chunk[5:, 2] == 0.0)


def test_no_server_is_a_server_unavailable_error():
    url = f"ws://127.0.0.1:{free_port()}"
    with pytest.raises(ServerUnavailableError, match="no policy server"):
        RemotePolicy(url, open_timeout=2)
    assert server_healthy(url, timeout=1) is False


def test_an_address_that_is_not_a_websocket_is_a_config_error():
    with pytest.raises(ConfigError, match="ws://HOST:PORT"):
        RemotePolicy("http://127.0.0.1:8000")


def test_an_error_reply_is_a_server_reply_error_naming_the_problem(server):
    with RemotePolicy(server.url) as policy:
        obs = observation()
        del obs["instruction"]
        with pytest.raises(ServerReplyError, match="'instruction'"):
            policy.act(obs)
        assert policy.act(observation()).horizon == 60  # the connection is still usable
    with RemotePolicy(server.url, keys=("images", "q", "gripper", "instruction", "absent")) as policy:
        with pytest.raises(ConfigError, match="absent"):
            policy.act(observation())


def test_a_server_that_goes_away_is_a_server_unavailable_error():
    running = PolicyServer(FakeService(), host="127.0.0.1", port=0).start()
    assert server_healthy(running.url)
    policy = RemotePolicy(running.url)
    running.close()
    with pytest.raises(ServerUnavailableError):
        policy.act(observation())


def test_no_reply_in_time_is_a_server_unavailable_error():
    with PolicyServer(FakeService(delay=1.0), host="127.0.0.1", port=0) as running:
        policy = RemotePolicy(running.url, timeout=0.2)
        with pytest.raises(ServerUnavailableError, match="within 0.2 s"):
            policy.act(observation())
