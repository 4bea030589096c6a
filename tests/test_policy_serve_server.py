"""Tests of dele.serve.server: openpi's websocket protocol, on the loopback, with a stand-in service."""

from __future__ import annotations

import subprocess
import sys
import threading
import time
import urllib.request

import numpy as np
import pytest
import websockets.sync.client
from dele.serve.server import PolicyServer
from serve_helpers import FakeService, observation

from dele_wbc.remote.codec import packb, unpackb


@pytest.fixture
def served():
    service = FakeService()
    with PolicyServer(service, host="127.0.0.1", port=0) as server:
        yield service, server


def connect(server: PolicyServer):
    ws = websockets.sync.client.connect(server.url, compression=None, max_size=None, open_timeout=10, legacy=True)
    return ws, unpackb(ws.recv(timeout=10))


def test_metadata_on_connect_and_a_reply_with_openpi_s_keys(served):
    service, server = served
    ws, metadata = connect(server)
    assert metadata == service.metadata
    ws.send(packb(observation()))
    reply = unpackb(ws.recv(timeout=10))
    assert reply["actions"].shape == (60, 14)
    assert set(reply) == {"actions", "policy_timing", "server_timing"}
    assert reply["server_timing"]["infer_ms"] >= 0 and "prev_total_ms" not in reply["server_timing"]
    ws.send(packb(observation()))
    assert unpackb(ws.recv(timeout=10))["server_timing"]["prev_total_ms"] > 0  # the previous turn, as openpi's
    ws.close()


def test_healthz_over_http(served):
    _, server = served
    with urllib.request.urlopen(f"http://127.0.0.1:{server.port}/healthz", timeout=5) as reply:
        assert reply.status == 200 and reply.read() == b"OK\n"


@pytest.mark.parametrize(
    ("message", "named"),
    [
        (b"\xc1\xc1 not msgpack", "not a msgpack message"),
        ("a text frame", "binary msgpack message"),
        (packb([1, 2, 3]), "map of observation fields"),
        (packb({k: v for k, v in observation().items() if k != "instruction"}), "'instruction'"),
        (packb({k: v for k, v in observation().items() if k != "images"}), "'images'"),
        (
            packb({**observation(), "images": {**observation()["images"], "head": np.zeros((3, 96, 96), np.uint8)}}),
            "images['head'] has shape (3, 96, 96)",
        ),
        (packb({**observation(), "prefix": {"actions": np.zeros((4, 13)), "delay": 1}}), "bad 'prefix'"),
    ],
)
def test_a_bad_request_gets_an_error_naming_it_and_the_connection_survives(served, message, named):
    _, server = served
    ws, _ = connect(server)
    ws.send(message)
    reply = ws.recv(timeout=10)
    assert isinstance(reply, str) and reply.startswith("bad request:") and named in reply, reply
    ws.send(packb(observation()))  # the same connection answers the next request
    assert unpackb(ws.recv(timeout=10))["actions"].shape == (60, 14)
    ws.close()


def test_an_unexpected_failure_sends_the_traceback_closes_that_connection_and_the_server_serves_on(served):
    _, server = served
    ws, _ = connect(server)
    ws.send(packb(observation(instruction="fail")))
    reply = ws.recv(timeout=10)
    assert isinstance(reply, str) and "an unexpected failure" in reply and "Traceback" in reply
    with pytest.raises(websockets.exceptions.ConnectionClosed):
        ws.recv(timeout=10)
    assert ws.close_code == 1011
    other, _ = connect(server)
    other.send(packb(observation()))
    assert unpackb(other.recv(timeout=10))["actions"].shape == (60, 14)
    other.close()


def test_each_connection_has_its_own_session(served):
    _, server = served
    a, _ = connect(server)
    b, _ = connect(server)
    a.send(packb({**observation(), "seed": 7}))
    assert unpackb(a.recv(timeout=10))["actions"][0, :2].tolist() == [0.007, 0.001]
    b.send(packb(observation()))
    assert unpackb(b.recv(timeout=10))["actions"][0, :2].tolist() == [0.0, 0.001]
    a.send(packb(observation()))
    assert unpackb(a.recv(timeout=10))["actions"][0, :2].tolist() == [0.007, 0.002]
    a.close()
    b.close()


def test_two_clients_at_once_both_get_their_replies():
    service = FakeService(delay=0.3)
    with PolicyServer(service, host="127.0.0.1", port=0) as server:
        replies = {}

        def client(seed: int) -> None:
            ws, _ = connect(server)
            ws.send(packb({**observation(seed), "seed": seed}))
            replies[seed] = unpackb(ws.recv(timeout=20))
            ws.close()

        threads = [threading.Thread(target=client, args=(s,)) for s in (1, 2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(30)
        assert sorted(replies) == [1, 2]
        assert [replies[s]["actions"][0, 0] for s in (1, 2)] == [0.001, 0.002]


def test_health_checks_are_answered_while_the_policy_infers():
    service = FakeService(delay=2.0)
    with PolicyServer(service, host="127.0.0.1", port=0) as server:
        ws, _ = connect(server)
        ws.send(packb(observation()))
        assert service.started.wait(10)
        start = time.perf_counter()
        with urllib.request.urlopen(f"http://127.0.0.1:{server.port}/healthz", timeout=5) as reply:
            assert reply.status == 200
        assert time.perf_counter() - start < 1.0, "the health check waited for the inference"
        assert service.finished == 0  # it was answered during the inference
        assert unpackb(ws.recv(timeout=10))["actions"].shape == (60, 14)
        ws.close()


CLIENT = """
import sys, websockets.sync.client
from dele_wbc.remote.codec import packb
sys.path.insert(0, {tests!r})
from serve_helpers import observation
ws = websockets.sync.client.connect({url!r}, compression=None, max_size=None, legacy=True)
ws.recv()
ws.send(packb(observation()))
print("sent", flush=True)
ws.recv()
"""


@pytest.mark.slow
def test_a_client_killed_mid_request_does_not_stop_the_server(tmp_path):
    """A client process sends a request and is killed (SIGKILL) while the policy infers; the
    server finishes that inference, drops its reply and answers the next client."""
    from pathlib import Path

    service = FakeService(delay=1.0)
    with PolicyServer(service, host="127.0.0.1", port=0) as server:
        code = CLIENT.format(tests=str(Path(__file__).parent), url=server.url)
        proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
        try:
            assert proc.stdout.readline().strip() == "sent"
            assert service.started.wait(20)
        finally:
            proc.kill()
            proc.wait(10)
        deadline = time.monotonic() + 10
        while service.finished < 1 and time.monotonic() < deadline:  # the killed client's inference ends
            time.sleep(0.05)
        assert service.finished == 1
        ws, _ = connect(server)
        ws.send(packb(observation()))
        assert unpackb(ws.recv(timeout=10))["actions"].shape == (60, 14)
        ws.close()
        with urllib.request.urlopen(f"http://127.0.0.1:{server.port}/healthz", timeout=5) as reply:
            assert reply.status == 200


def test_a_port_in_use_is_an_os_error(served):
    _, server = served
    with pytest.raises(OSError):
        PolicyServer(FakeService(), host="127.0.0.1", port=server.port).start()
