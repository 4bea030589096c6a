"""Trials as Ray tasks (``dele_wbc.eval.cluster``), on a local Ray instance with 2 CPUs.

Also the check that serial, 2 local workers and Ray give equal records on
the real door (3 short trials).
"""

from __future__ import annotations

import socket
import subprocess
import sys
import textwrap
import time

import pytest
from eval_fakes import FakeFactory, Policy, broken_env, fake_env

from dele_wbc.errors import ConfigError
from dele_wbc.eval import EnvSpec, Factory, evaluate, without_timings
from dele_wbc.eval.cluster import _host_port, check_ray_arg, probe_address
from dele_wbc.eval.worker import RemoteTraceback


def test_importing_dele_wbc_never_imports_ray():
    code = "import sys, dele_wbc, dele_wbc.eval, dele_wbc.eval.cluster; sys.exit('ray' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_ray_argument():
    assert check_ray_arg(None) is None and check_ray_arg(False) is None
    assert check_ray_arg(True) is True and check_ray_arg(" auto ") == "auto"
    for bad in (1, "", 2.5, ["auto"]):
        with pytest.raises(ConfigError, match="ray must be"):
            check_ray_arg(bad)
    assert _host_port("10.0.0.5:6380") == ("10.0.0.5", 6380)
    assert _host_port("head") == ("head", 6379)
    assert _host_port("ray://head") == ("head", 10001)
    assert _host_port("[::1]:7000") == ("::1", 7000)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_address_that_does_not_answer_is_a_config_error_without_waiting():
    address = f"127.0.0.1:{free_port()}"  # nothing listens there
    t = time.perf_counter()
    with pytest.raises(ConfigError, match=f"Ray address '{address}' does not answer"):
        evaluate(Policy(), FakeFactory(), n_trials=1, progress=False, ray=address)
    with socket.socket() as server:  # something listens, but says nothing
        server.bind(("127.0.0.1", 0))
        server.listen()
        silent = f"127.0.0.1:{server.getsockname()[1]}"
        with pytest.raises(ConfigError, match=f"'{silent}'"):
            probe_address(silent, timeout_s=0.5)
    with pytest.raises(ConfigError, match="does not answer"):
        probe_address("192.0.2.1:6379", timeout_s=0.5)  # TEST-NET-1: nothing routes there
    assert time.perf_counter() - t < 10.0


GRPC_LOOKALIKE = textwrap.dedent("""
    import socket, sys, threading, time
    from dele_wbc.errors import ConfigError
    from dele_wbc.eval.cluster import ray_session

    # answers the probe as a gRPC server would (an HTTP/2 SETTINGS frame), then says nothing
    server = socket.create_server(("127.0.0.1", 0))
    conns = []

    def serve():
        while True:
            conn, _ = server.accept()
            conns.append(conn)
            conn.sendall(bytes([0, 0, 0, 4, 0, 0, 0, 0, 0]))

    threading.Thread(target=serve, daemon=True).start()
    address = f"127.0.0.1:{server.getsockname()[1]}"
    t = time.monotonic()
    try:
        with ray_session(address, timeout_s=1.0, init_timeout_s=3.0):
            sys.exit("joined a cluster that is not there")
    except ConfigError as exc:
        print(f"{time.monotonic() - t:.1f}", exc)
""")


@pytest.mark.slow
def test_an_address_that_passes_the_probe_but_is_no_ray_node_is_a_config_error_in_seconds():
    pytest.importorskip("ray")
    done = subprocess.run(
        [sys.executable, "-c", GRPC_LOOKALIKE], capture_output=True, text=True, timeout=120
    )  # a process of its own: the ray.init given up on goes on in a daemon thread until it exits
    assert done.returncode == 0, done.stderr[-2000:]
    seconds, message = done.stdout.strip().split(" ", 1)
    assert "Ray address '127.0.0.1:" in message and "within 3 s" in message
    assert float(seconds) < 3.0 + 2.0, "ray.init is given up at its deadline"


def test_no_cluster_for_auto(monkeypatch):
    ray = pytest.importorskip("ray")
    if ray.is_initialized():
        pytest.skip("a Ray instance is connected")
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    from ray._private import services

    monkeypatch.setattr(services, "find_gcs_addresses", lambda: set())
    monkeypatch.setattr(services, "find_bootstrap_address", lambda temp_dir: None)
    with pytest.raises(ConfigError, match="ray='auto' found no running Ray cluster"):
        evaluate(Policy(), FakeFactory(), n_trials=1, progress=False, ray="auto")


@pytest.mark.slow
def test_serial_two_workers_and_ray_give_equal_door_records(ray_local):
    env = EnvSpec("door", n_exec=15, image_size=(32, 32))
    records = {}
    for label, kwargs in (("serial", {}), ("workers", {"workers": 2}), ("ray", {"ray": True})):
        result = evaluate(
            Factory("dele_wbc.experts:DoorExpert"), env, n_trials=3, max_chunks=4, progress=False, **kwargs
        )
        records[label] = without_timings(result.to_json())
    assert records["serial"]["per_episode"][2]["seed"] == 2
    assert records["serial"]["per_episode"][0]["n_chunks"] == 4
    assert records["serial"] == records["workers"] == records["ray"]


@pytest.mark.slow
def test_faults_on_ray_end_only_their_trials(ray_local):
    policy = Factory(Policy, {"fail_at": {1: 2}, "exit_at": {2: 3}})
    result = evaluate(policy, Factory(fake_env), n_trials=4, progress=False, ray=True)
    t = result.trials
    assert [x.seed for x in t] == [0, 1, 2, 3]
    assert t[1].end == "policy_error" and t[1].highest_stage == 2
    assert t[2].end == "worker_died" and t[2].error.startswith("worker process died: WorkerCrashedError")
    assert (t[2].n_chunks, t[2].sim_time) == (None, None), "Ray tasks report no progress: unknown"
    serial = without_timings(evaluate(Policy(), FakeFactory(), n_trials=4, progress=False).to_json())
    got = without_timings(result.to_json())
    assert [got["per_episode"][k] for k in (0, 3)] == [serial["per_episode"][k] for k in (0, 3)]
    with pytest.raises(RuntimeError, match="physics diverged") as info:
        evaluate(Policy(), broken_env, n_trials=2, progress=False, ray=True)
    assert isinstance(info.value.__cause__, RemoteTraceback)


def test_ray_with_workers_is_a_config_error():
    with pytest.raises(ConfigError, match="not both"):
        evaluate(Policy(), FakeFactory(), n_trials=1, progress=False, ray=True, workers=2)
