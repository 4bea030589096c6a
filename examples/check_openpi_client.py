"""Drive the DELE policy server with openpi's own client (``openpi_client.WebsocketClientPolicy``).

Run it with a Python that has openpi-client, not this project's environment
(openpi-client asks for numpy < 2), e.g.::

    python3.11 -m venv /tmp/openpi_venv
    /tmp/openpi_venv/bin/pip install "numpy<2" msgpack websockets typing_extensions
    /tmp/openpi_venv/bin/pip install --no-deps openpi-client
    python -m dele.serve --port 8000 &                 # this project's environment
    /tmp/openpi_venv/bin/python examples/check_openpi_client.py --port 8000

or let it start the server itself with ``--start PYTHON`` (this project's
interpreter; the server listens on a free port of 127.0.0.1 and is stopped at
the end). It prints the server's metadata, a chunk's shape and the reply's
keys and timings, a chunk with a real-time chunking prefix, the error a
request without an instruction gets, and the health check. Not run in CI.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
from openpi_client.websocket_client_policy import WebsocketClientPolicy

ROOT = Path(__file__).resolve().parents[1]
VIEWS = ("head", "left_wrist", "right_wrist")


def observation(rng: np.random.Generator, side: int, state_dim: int) -> dict:
    return {
        "images": {v: rng.integers(0, 256, size=(side, side, 3), dtype=np.uint8) for v in VIEWS},
        "state": rng.normal(scale=0.3, size=state_dim),
        "prompt": "open the door",  # openpi's name for the instruction
    }


def start_server(python: str) -> tuple[subprocess.Popen, str, int]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "policy")])}
    proc = subprocess.Popen([python, "-m", "dele.serve", "--port", "0"], stderr=subprocess.PIPE, text=True, env=env)
    while True:
        line = proc.stderr.readline()
        if not line:
            raise SystemExit("the server exited before listening")
        found = re.search(r"on ws://([\d.]+):(\d+)", line)
        if found:
            return proc, found.group(1), int(found.group(2))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8000)
    p.add_argument("--start", metavar="PYTHON", help="start `PYTHON -m dele.serve` on a free port first")
    p.add_argument("--chunks", type=int, default=10, help="chunks for the timing line")
    args = p.parse_args()
    proc = None
    if args.start:
        proc, args.host, args.port = start_server(args.start)
    try:
        client = WebsocketClientPolicy(args.host, args.port)
        meta = client.get_server_metadata()
        print("metadata:", meta)
        rng = np.random.default_rng(0)
        obs = observation(rng, meta["image_size"], meta["state_dim"])
        reply = client.infer({**obs, "seed": 0})
        actions = reply["actions"]
        print("actions:", actions.shape, actions.dtype, "reply keys:", sorted(reply))
        print("policy_timing:", reply["policy_timing"], "server_timing:", reply["server_timing"])
        prefix = {"actions": np.asarray(actions[15:45]), "delay": 5}
        guided = client.infer({**obs, "prefix": prefix})["actions"]
        print("prefix: first 5 rows equal the prefix's:", bool(np.array_equal(guided[:5], actions[15:20])))
        try:
            client.infer({k: v for k, v in obs.items() if k != "prompt"})
            print("error reply: none (unexpected)")
        except RuntimeError as exc:
            print("error reply:", str(exc).strip().splitlines()[-1])
        again = client.infer(obs)["actions"]
        print("the connection answers after the error:", again.shape)
        trips, inside = [], []
        for _ in range(args.chunks):
            start = time.perf_counter()
            reply = client.infer(obs)
            trips.append((time.perf_counter() - start) * 1e3)
            inside.append(reply["policy_timing"]["infer_ms"])
        over = statistics.median(t - i for t, i in zip(trips, inside, strict=True))
        print(
            f"round trip median {statistics.median(trips):.1f} ms, policy {statistics.median(inside):.1f} ms, "
            f"overhead {over:.2f} ms over {args.chunks} chunks"
        )
        with urllib.request.urlopen(f"http://{args.host}:{args.port}/healthz", timeout=5) as health:
            print("healthz:", health.status, health.read().decode().strip())
    finally:
        if proc is not None:
            proc.terminate()
            proc.wait(30)
    return 0


if __name__ == "__main__":
    sys.exit(main())
