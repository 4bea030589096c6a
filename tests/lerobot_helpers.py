"""A small synthetic dataset in the v3.0 layout, shared by tests/test_policy_lerobot_v3_*.py."""

from __future__ import annotations

import numpy as np
from dele.lerobot_v3 import DatasetWriter, EpisodeBuffer, Feature, LeRobotV3Dataset

H = 6
CAMS = ("observation.images.head", "observation.images.left_wrist", "observation.images.right_wrist")
FEATURES = {
    **{cam: Feature("video", (16, 24, 3)) for cam in CAMS},
    "observation.state": Feature("float32", (25,), [f"s{i}" for i in range(25)]),
    "observation.ee_pose": Feature("float64", (2, 4, 4)),
    "action": Feature("float32", (H, 14), {"step": None, "component": [f"a{i}" for i in range(14)]}),
    "action_is_pad": Feature("bool", (H,)),
    "sim_time": Feature("float64", (1,)),
}


def episode(n: int, rng: np.random.Generator, success: bool, task: str = "open the door") -> EpisodeBuffer:
    """``n`` frames of random features, label chunks padded past the end, textured moving views."""
    pad = np.arange(n)[:, None] + np.arange(H) > n - 1
    action = rng.normal(size=(n, H, 14))
    action[..., [6, 13]] = rng.integers(0, 2, size=(n, H, 2))
    videos = {}
    for k, cam in enumerate(CAMS):  # textured frames that change over time (a real test of the codec)
        base = rng.integers(0, 256, size=(1, 16, 24, 3))
        videos[cam] = ((base + 7 * k + 3 * np.arange(n)[:, None, None, None]) % 256).astype(np.uint8)
    return EpisodeBuffer(
        task=task,
        frames={
            "observation.state": rng.normal(size=(n, 25)),
            "observation.ee_pose": rng.normal(size=(n, 2, 4, 4)),
            "action": action,
            "action_is_pad": pad,
            "sim_time": 0.04 * np.arange(n),
        },
        videos=videos,
        meta={"success": success, "seed": int(rng.integers(10000, 20000))},
    )


def write(root, episodes, **kwargs) -> LeRobotV3Dataset:
    """Write ``episodes`` with ``FEATURES`` (success and seed columns, action padded by action_is_pad); open it."""
    with DatasetWriter(
        root,
        FEATURES,
        30,
        "astribot_s1",
        episode_columns={"success": "bool", "seed": "int64"},
        padded_by={"action": "action_is_pad"},
        extra_info={"dele": {"delta_mode": "incremental"}},
        **kwargs,
    ) as writer:
        for ep in episodes:
            writer.add_episode(ep)
    return LeRobotV3Dataset(root)


def three_episodes(root) -> tuple[list[EpisodeBuffer], LeRobotV3Dataset]:
    """Episodes of 13 (success), 9 (failed) and 11 (success, another task) frames, written at ``root``."""
    rng = np.random.default_rng(0)
    episodes = [episode(13, rng, True), episode(9, rng, False), episode(11, rng, True, task="close the door")]
    return episodes, write(root, episodes)
