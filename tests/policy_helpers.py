"""Small configs and inputs shared by the policy package's tests (tests/test_policy_*.py)."""

from __future__ import annotations

import torch
from dele.config import DeleConfig
from dele.model import DeleModel


def tiny_config(**overrides) -> DeleConfig:
    """A few-thousand-parameter DeleConfig: fast on one CPU thread, every code path present."""
    values = dict(
        hidden=32,
        heads=2,
        cond_depth=1,
        depth=2,
        mlp_ratio=2,
        horizon=8,
        views=3,
        vision_grid=(1, 2),
        vision_dim=16,
        text_dim=12,
        text_tokens=3,
        state_dim=5,
    )
    values.update(overrides)
    return DeleConfig(**values)


def randomized_model(cfg: DeleConfig, seed: int = 0, std: float = 0.3) -> DeleModel:
    """A model whose every parameter is random (the zero-initialised gates and heads too),
    so that each token's influence shows in the outputs."""
    torch.manual_seed(seed)
    model = DeleModel(cfg)
    with torch.no_grad():
        for p in model.parameters():
            p.normal_(0.0, std)
    return model.eval()


def condition_inputs(cfg: DeleConfig, batch: int = 2, seed: int = 1, pad_text: bool = True):
    """(text, text_mask, vision, state) of ``batch`` samples; the first text position always valid."""
    g = torch.Generator().manual_seed(seed)
    text = torch.randn(batch, cfg.text_tokens, cfg.text_dim, generator=g)
    mask = torch.ones(batch, cfg.text_tokens, dtype=torch.bool)
    if pad_text and cfg.text_tokens > 1:
        for i in range(1, batch):  # sample 0 unpadded; sample i keeps 1 + (i - 1) % (T - 1) positions
            mask[i, 1 + (i - 1) % (cfg.text_tokens - 1) :] = False
    vision = torch.randn(batch, cfg.vision_tokens, cfg.vision_dim, generator=g)
    state = torch.randn(batch, cfg.state_dim, generator=g)
    return text, mask, vision, state


def model_setup():
    """``(cfg, model, (text, mask, vision, state), actions, future, tau)``: a randomized tiny model,
    three samples (text padded) and their actions, future latents and flow times."""
    cfg = tiny_config()
    model = randomized_model(cfg)
    text, mask, vision, state = condition_inputs(cfg, batch=3)
    g = torch.Generator().manual_seed(5)
    actions = torch.randn(3, cfg.horizon, cfg.action_dim, generator=g)
    future = torch.randn(3, cfg.vision_tokens, cfg.vision_dim, generator=g)
    tau = torch.rand(3, generator=g)
    return cfg, model, (text, mask, vision, state), actions, future, tau


def flat_kv(out) -> list[torch.Tensor]:
    """A ``ModelOutput``'s condition keys and values, block by block, in one list."""
    return [t for kv in out.condition_kv for t in kv]


def model_terms(cfg: DeleConfig, future: bool = True) -> int:
    """The rounded operations on the longest chain through ``DeleModel`` (for ``float_tol``).

    Each reduction of length ``n`` (a dot product, a norm's mean, a softmax's sum) counts ``n``.
    A layer of width ``d``, head size ``h_d``, ``S`` tokens and an MLP ``d -> r d -> d``: RMSNorm
    (``d``), the QKV projection (``d``), QKNorm (``h_d``), the logits (``h_d``), the softmax's sum
    and the weighted sum of values (``S`` each), the output projection (``d``), the second RMSNorm
    (``d``) and the MLP (``d + r d``). Then ``cond_depth + noise_layers + depth`` such layers, plus the input
    projections (their widest input), the timestep embedding and the layer's modulation
    (``d + r d``, then ``d``) and the head (RMSNorm ``d``, projection ``d``).
    """
    d, r, hd = cfg.hidden, cfg.mlp_ratio, cfg.head_dim
    tokens = cfg.condition_tokens + cfg.horizon + (cfg.vision_tokens if future else 0)
    layer = 5 * d + r * d + 2 * hd + 2 * tokens
    inputs = max(cfg.text_dim, cfg.vision_dim, cfg.state_dim, cfg.action_dim)
    time = (d + r * d) + d
    return inputs + time + (cfg.cond_depth + cfg.noise_layers + cfg.depth) * layer + 2 * d
