"""A synthetic feature cache: a small learnable ``data.FeatureCache`` for tests and smoke runs.

It has the form of a cache computed from a recorded dataset (``data``'s
docstring) without any recording or encoder: per episode a goal g and per
frame the phase p = t / frames; the views' features, q_t and the action
labels are fixed smooth functions of (g, p), so a model can learn them in a
few hundred steps on a CPU. The tests use it for the dataset, the loss, the
training loop and inference; ``python -m dele.train --synthetic`` writes one
before training (a smoke run of the whole pipeline).
"""

from __future__ import annotations

import numpy as np

from .config import DeleConfig
from .data import FeatureCache


def synthetic_cache(
    cfg: DeleConfig, episodes: int = 2, frames: int = 48, seed: int = 0, failed: tuple[int, ...] = ()
) -> FeatureCache:
    """A small learnable ``FeatureCache`` of ``cfg``'s sizes (tests and smoke runs).

    Each episode draws a goal g; at frame t with phase p = t / frames the
    views' features, q_t and the action labels are fixed smooth functions of
    (g, p), the gripper closes for p >= 0.5, and chunk steps past the
    episode's end are padded (zero deltas, last gripper bit) and masked.
    Episodes listed in ``failed`` are flagged unsuccessful.
    """
    rng = np.random.default_rng(seed)
    h, a, nv, c = cfg.horizon, cfg.action_dim, cfg.vision_tokens, cfg.vision_dim
    w_v = rng.normal(size=(4, nv * c)).astype(np.float32) / 2
    w_s = rng.normal(size=(4, cfg.state_dim)).astype(np.float32)
    w_a = rng.normal(size=(4, a)).astype(np.float32)
    cont = list(cfg.continuous_dims)
    out: dict[str, list] = {
        k: [] for k in ("vision", "state", "actions", "action_mask", "future_index", "episode_index", "success")
    }
    start = 0
    for e in range(episodes):
        g = rng.normal(size=2).astype(np.float32)
        phase = np.arange(frames + h, dtype=np.float32) / frames
        basis = np.stack(
            [np.full_like(phase, g[0]), np.full_like(phase, g[1]), np.sin(np.pi * phase), np.cos(np.pi * phase)], axis=1
        )  # (frames + h, 4)
        step_actions = np.zeros((frames + h, a), np.float32)
        step_actions[:, cont] = (0.01 * np.tanh(basis @ w_a))[:, cont]
        grip = (phase >= 0.5).astype(np.float32)
        for d in cfg.gripper_dims:
            step_actions[:, d] = grip
        for t in range(frames):
            chunk = step_actions[t : t + h].copy()
            valid = np.arange(t, t + h) < frames
            chunk[~valid, :] = 0.0
            last = step_actions[frames - 1, list(cfg.gripper_dims)]
            for j, d in enumerate(cfg.gripper_dims):
                chunk[~valid, d] = last[j]
            out["actions"].append(chunk)
            out["action_mask"].append(valid)
            out["vision"].append(
                np.maximum(basis[t] @ w_v, -0.2).reshape(nv, c) + 0.01 * rng.normal(size=(nv, c)).astype(np.float32)
            )
            out["state"].append(basis[t] @ w_s)
            out["future_index"].append(start + min(t + h, frames - 1))
            out["episode_index"].append(e)
            out["success"].append(e not in failed)
        start += frames
    n = episodes * frames
    text = rng.normal(size=(1, cfg.text_tokens, cfg.text_dim)).astype(np.float32)
    cache = FeatureCache(
        text=text,
        text_mask=np.ones((1, cfg.text_tokens), bool),
        vision=np.stack(out["vision"]).astype(np.float32),
        state=np.stack(out["state"]).astype(np.float32),
        actions=np.stack(out["actions"]),
        action_mask=np.stack(out["action_mask"]),
        future_index=np.asarray(out["future_index"], np.int64),
        task_index=np.zeros(n, np.int64),
        episode_index=np.asarray(out["episode_index"], np.int64),
        success=np.asarray(out["success"], bool),
        instructions=("open the door",),
        meta={
            "fps": 30,
            "delta_mode": "incremental",
            "source": "synthetic",
            "text_encoder": cfg.text_encoder,
            "vision_encoder": cfg.vision_encoder,
        },
    )
    cache.validate(cfg)
    return cache
