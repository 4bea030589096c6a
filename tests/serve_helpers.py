"""A stand-in service and observations for the policy server's and RemotePolicy's tests (loopback only)."""

from __future__ import annotations

import threading
import time

import numpy as np
from dele.serve.request import parse_request

VIEW_NAMES = ("head", "left_wrist", "right_wrist")


def observation(seed: int = 0, side: int = 96, instruction: str = "open the door") -> dict:
    """A door-like observation: three random views, 23 joints, 2 gripper openings."""
    rng = np.random.default_rng(seed)
    return {
        "images": {v: rng.integers(0, 256, size=(side, side, 3), dtype=np.uint8) for v in VIEW_NAMES},
        "q": rng.normal(scale=0.3, size=23),
        "gripper": np.zeros(2),
        "instruction": instruction,
    }


class FakeService:
    """Checks requests as the DELE service does and answers a chunk that encodes the session's
    seed and call count (column 0: seed / 1000, column 1: calls / 1000), after ``delay`` seconds.
    The instruction ``"fail"`` raises an unexpected error."""

    metadata = {"policy": "fake", "accepts_seed": True, "accepts_prefix": True}

    def __init__(self, delay: float = 0.0) -> None:
        self.delay = delay
        self.started = threading.Event()
        self.finished = 0

    def new_session(self) -> dict:
        return {"seed": 0, "calls": 0}

    def infer(self, message, session: dict) -> dict:
        request = parse_request(message, 3, 25)
        self.started.set()
        time.sleep(self.delay)
        if request.instruction == "fail":
            raise RuntimeError("an unexpected failure")
        if request.seed is not None:
            session["seed"] = request.seed
        session["calls"] += 1
        actions = np.zeros((60, 14))
        actions[:, 0] = session["seed"] / 1000
        actions[:, 1] = session["calls"] / 1000
        if request.prefix is not None:
            actions[: request.prefix.delay] = request.prefix.actions[: request.prefix.delay]
        self.finished += 1
        return {"actions": actions, "policy_timing": {"infer_ms": self.delay * 1e3}}
