"""``round_trip_overhead``: what the server adds to a chunk on the loopback.

One policy answers both ways, alternately on the same observation: in-process
(``DeleChunkPolicy.chunk``, what ``act`` computes before validating) and
through a ``PolicyServer`` on 127.0.0.1 driven by
``dele_wbc.remote.RemotePolicy.infer`` (the server in a thread of this
process; the client's validation, which ``act`` does either way, is left
out). Per remote chunk the overhead is the client's round trip less the
policy's own computation (the reply's ``policy_timing.infer_ms``): encoding,
the websocket, the hand-overs between the event loop and the worker thread,
the request's checks, decoding. The medians are reported; the first
``warmup`` chunks of each way are left out (caches, first allocations). On a
loaded CPU each hand-over also waits for the scheduler.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dele_wbc.remote import RemotePolicy

from ..inference import VIEWS, observation_state
from ..runner import DeleChunkPolicy
from .server import PolicyServer
from .service import DeleService


@dataclass(frozen=True)
class RoundTrip:
    """Medians over the measured chunks [ms].

    Attributes:
        chunks: chunks measured each way.
        in_process_ms: the chunk in process.
        remote_ms: the client's round trip through the server (encoding to decoding).
        policy_ms: the policy's computation inside the server.
        overhead_ms: round trip less the policy's computation, per chunk.
    """

    chunks: int
    in_process_ms: float
    remote_ms: float
    policy_ms: float
    overhead_ms: float


def demo_observation(policy: DeleChunkPolicy, seed: int = 0) -> dict:
    """A door-like observation of random views at the checkpoint's image size."""
    cfg = policy.policy.config
    rng = np.random.default_rng(seed)
    side = cfg.image_size
    return {
        "images": {v: rng.integers(0, 256, size=(side, side, 3), dtype=np.uint8) for v in VIEWS[: cfg.views]},
        "q": rng.normal(scale=0.3, size=cfg.state_dim - 2),
        "gripper": np.zeros(2),
        "instruction": "open the door",
    }


def round_trip_overhead(
    checkpoint: str | Path | None = None,
    chunks: int = 20,
    warmup: int = 2,
    policy: DeleChunkPolicy | None = None,
    observation: dict | None = None,
) -> RoundTrip:
    """Measure ``chunks`` chunks each way (see the module docstring).

    Args:
        checkpoint: loaded when no ``policy`` is given (default: the committed door checkpoint).
        policy: the policy to measure (its sampler is reseeded).
        observation: what is sent (default ``demo_observation``).
    """
    policy = DeleChunkPolicy(checkpoint) if policy is None else policy
    obs = demo_observation(policy) if observation is None else observation
    local, remote, inside, overhead = [], [], [], []
    with PolicyServer(DeleService(policy), host="127.0.0.1", port=0) as server:
        with RemotePolicy(server.url) as client:
            policy.reset(0)
            for i in range(warmup + chunks):
                start = time.perf_counter()
                policy.chunk(obs["images"], observation_state(obs), obs["instruction"])
                local_ms = (time.perf_counter() - start) * 1e3
                start = time.perf_counter()
                client.infer(dict(obs))
                remote_ms = (time.perf_counter() - start) * 1e3
                if i >= warmup:
                    policy_ms = float(client.last_reply["policy_timing"]["infer_ms"])
                    local.append(local_ms)
                    remote.append(remote_ms)
                    inside.append(policy_ms)
                    overhead.append(remote_ms - policy_ms)
    med = statistics.median
    return RoundTrip(chunks, med(local), med(remote), med(inside), med(overhead))
