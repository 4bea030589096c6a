"""``DeleService``: a ``DeleChunkPolicy`` answering the server's requests, one sampler per connection.

Each connection is a session with its own noise generator, seeded 0 when it
opens (as ``DeleChunkPolicy`` is after construction) and reseeded by a
request's ``seed``: a client that sends the seeds of an in-process trial gets
that trial's chunks, whatever other clients ask meanwhile. ``infer`` reads the
request (``request.parse_request``) and returns the reply openpi's policies
give: ``actions`` (H, 14) float64 (``DeleChunkPolicy.chunk``: limited to the
interface's bounds, the prefix's rows during the delay), ``state`` (q_t as
read) and ``policy_timing`` (``infer_ms``: the chunk's computation).

``infer`` is not reentrant (one model, its caches): the server calls it from
one worker thread.
"""

from __future__ import annotations

import time
from typing import Any

import torch

from dele_wbc.actions import ACTION_DIM

from ..inference import VIEWS
from ..runner import DeleChunkPolicy
from .request import parse_request


class DeleService:
    """The policy the server serves; see the module docstring.

    Args:
        policy: the loaded policy.
    """

    def __init__(self, policy: DeleChunkPolicy) -> None:
        self.policy = policy
        cfg = policy.policy.config
        self.metadata: dict[str, Any] = {
            "policy": policy.name,
            "checkpoint": policy.checkpoint.name,
            "action_horizon": cfg.horizon,
            "action_dim": ACTION_DIM,
            "views": list(VIEWS[: cfg.views]),
            "image_size": cfg.image_size,
            "state_dim": cfg.state_dim,
            "accepts_seed": True,
            "accepts_prefix": True,
            "rtc": policy.rtc.to_dict(),
        }

    def new_session(self) -> torch.Generator:
        """A connection's sampler state, seeded 0."""
        return torch.Generator().manual_seed(0)

    def infer(self, message: Any, session: torch.Generator) -> dict[str, Any]:
        """The reply to one decoded request (``RequestError`` naming a bad key)."""
        cfg = self.policy.policy.config
        request = parse_request(message, cfg.views, cfg.state_dim)
        if request.seed is not None:
            session.manual_seed(request.seed)
        start = time.perf_counter()
        actions = self.policy.chunk(
            request.images, request.state, request.instruction, request.prefix, generator=session
        )
        infer_ms = (time.perf_counter() - start) * 1e3
        return {"actions": actions, "state": request.state, "policy_timing": {"infer_ms": infer_ms}}
