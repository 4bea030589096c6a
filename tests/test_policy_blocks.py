"""Tests of dele.blocks: the streams' layers start as the identity, and the noise layer's mask hides the future."""

from __future__ import annotations

import torch
from dele.attention import ACTION, FUTURE, block_mask
from dele.blocks import JointBlock, NoiseLayer, StreamLayer
from float_helpers import float_tol
from policy_helpers import tiny_config


def _randomize(module: torch.nn.Module, seed: int = 0) -> torch.nn.Module:
    torch.manual_seed(seed)
    with torch.no_grad():
        for p in module.parameters():
            p.normal_(0.0, 0.3)
    return module.eval()


@torch.no_grad()
def test_fresh_layers_are_the_identity():
    cfg = tiny_config()
    torch.manual_seed(0)
    x, t = torch.randn(2, 7, cfg.hidden), torch.randn(2, cfg.hidden)
    assert torch.equal(NoiseLayer(cfg)(x, t, None), x)
    layer = StreamLayer(cfg.hidden, cfg.heads, cfg.mlp_ratio, cfg.norm_eps)
    assert all(torch.all(m == 0) for m in layer.modulation(t))
    x_c = torch.randn(2, 4, cfg.hidden)
    x_c2, x_n2, _ = JointBlock(cfg, last=False)(x_c, t, x, t, None)
    assert torch.equal(x_c2, x_c) and torch.equal(x_n2, x)


@torch.no_grad()
def test_noise_layer_actions_never_see_the_future_tokens():
    cfg = tiny_config()
    layer = _randomize(NoiseLayer(cfg))
    g = torch.Generator().manual_seed(1)
    h, f = cfg.horizon, cfg.vision_tokens
    x = torch.randn(2, h + f, cfg.hidden, generator=g)
    t = torch.randn(2, cfg.hidden, generator=g)
    groups = torch.tensor([ACTION] * h + [FUTURE] * f)
    mask = block_mask(groups, groups)
    base = layer(x, t, mask)
    moved = x.clone()
    moved[:, h:] += 5.0 * torch.randn(2, f, cfg.hidden, generator=g)
    out = layer(moved, t, mask)
    assert torch.equal(out[:, :h], base[:, :h])  # masked keys, same kernels: bit for bit
    assert (out[:, h:] - base[:, h:]).abs().max() > 1e-3  # the future tokens do see the actions and themselves
    alone = layer(x[:, :h], t, None)  # inference: the future tokens dropped, no mask
    # RMSNorm, the QKV, QKNorm, the logits, softmax and values over h + f keys, the MLP, the modulation
    terms = 6 * cfg.hidden + cfg.mlp_ratio * cfg.hidden + 2 * cfg.head_dim + 2 * (h + f)
    assert torch.allclose(alone, base[:, :h], atol=float_tol(alone, base, terms=terms), rtol=0)
    changed = x.clone()
    changed[:, 0] += 1.0
    assert (layer(changed, t, mask)[:, h:] - base[:, h:]).abs().max() > 1e-3  # and the actions reach them
