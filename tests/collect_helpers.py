"""Synthetic step records shared by the dele.collect tests (tests/test_policy_collect_*.py)."""

from __future__ import annotations

import numpy as np
from dele.collect.config import CAMERAS

N_STEPS = 6
HORIZON = 4


def steps(n: int = N_STEPS, images: bool = True) -> list[dict]:
    """Step records of a robot at rest whose left target moves 1 cm along x per step."""
    out = []
    for t in range(n):
        obs = {
            "q": np.zeros(23),
            "qd": np.zeros(23),
            "gripper": np.array([0.01, 0.0]),
            "ee_poses": np.stack([np.eye(4), np.eye(4)]),
        }
        if images:
            obs["images"] = {cam: np.full((8, 8, 3), t, dtype=np.uint8) for cam in CAMERAS}
        target = np.stack([np.eye(4), np.eye(4)])
        target[0, 0, 3] = 0.01 * (t + 1)
        out.append(
            {"observation": obs, "target_poses": target, "gripper_command": np.array([t >= 3, 0]), "time": 0.04 * t}
        )
    return out


def collect_recorded(root, episodes: int = 1, **options):
    """``dele.collect.collect`` of the door into ``root`` (32 px views, no progress bar), with
    what the recorder handed over for each episode: ``(result, [(meta, arrays), ...])``."""
    from dele.collect.collection import collect

    recorded = []
    options = {"image_size": 32, "progress": False, **options}
    result = collect("door", episodes, root, on_episode=lambda meta, arrays: recorded.append((meta, arrays)), **options)
    return result, recorded
