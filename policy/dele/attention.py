"""Normalisation, QKNorm, the block mask and masked attention.

QKNorm (the paper) maps each head's query and key to unit length,
``x' = x / ||x||_2``, before their product. Unit vectors give logits in
[-1, 1], too flat to attend; the logits are therefore multiplied by a
learnable per-head temperature (Henry et al. 2020, "Query-Key Normalization
for Transformers"), initialised to ``sqrt(head_dim)``: the logit size of
unnormalised attention with queries and keys of norm ``sqrt(head_dim)``.

Block mask. Each token carries a group: 0 = condition (language, current
observation, q_t), 1 = action, 2 = future observation. Query i may attend
key j iff ``group[j] <= group[i]`` and key j is valid (not padding):

    condition -> condition           (L and O_t attend to each other only)
    action    -> condition, action
    future    -> condition, action, future

Nothing attends to the future tokens, so dropping them leaves every other
output unchanged, and the condition tokens' keys and values do not depend on
the noise tokens, so they can be computed once per chunk.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

CONDITION, ACTION, FUTURE = 0, 1, 2
"""Token groups of the block mask."""


def rms_norm(x: Tensor, eps: float) -> Tensor:
    """``x / sqrt(mean(x^2) + eps)`` along the last axis (no learnable weight)."""
    return F.rms_norm(x, (x.shape[-1],), eps=eps)


def qk_norm(x: Tensor) -> Tensor:
    """l2 normalisation along the last axis (each head's dimension)."""
    return F.normalize(x, dim=-1, eps=1e-12)


def block_mask(query_groups: Tensor, key_groups: Tensor, key_valid: Tensor | None = None) -> Tensor:
    """Boolean attention mask (True = may attend).

    Args:
        query_groups: (Sq,) int groups of the queries.
        key_groups: (Sk,) int groups of the keys.
        key_valid: optional (B, Sk) bool, False for padded keys.

    Returns:
        (1, 1, Sq, Sk) or, with ``key_valid``, (B, 1, Sq, Sk) bool.
    """
    allowed = key_groups[None, :] <= query_groups[:, None]
    allowed = allowed[None, None]
    if key_valid is not None:
        allowed = allowed & key_valid[:, None, None, :].bool()
    return allowed


def split_heads(x: Tensor, heads: int) -> Tensor:
    """(B, S, heads * hd) -> (B, heads, S, hd)."""
    b, s, _ = x.shape
    return x.view(b, s, heads, -1).transpose(1, 2)


def merge_heads(x: Tensor) -> Tensor:
    """(B, heads, S, hd) -> (B, S, heads * hd)."""
    b, h, s, hd = x.shape
    return x.transpose(1, 2).reshape(b, s, h * hd)


def attend(q: Tensor, k: Tensor, v: Tensor, mask: Tensor | None, temperature: Tensor) -> Tensor:
    """``softmax(temperature * q k^T + mask) v`` with q and k already QK-normalised.

    Args:
        q: (B, h, Sq, hd); k, v: (B, h, Sk, hd).
        mask: bool, broadcastable to (B, h, Sq, Sk); every query needs one True key.
            None: every query attends every key.
        temperature: (h,) per-head logit scale.

    Returns:
        (B, h, Sq, hd).
    """
    q = q * temperature.view(1, -1, 1, 1).to(q.dtype)
    return F.scaled_dot_product_attention(q, k, v, attn_mask=mask, scale=1.0)


class SelfAttentionLayer(nn.Module):
    """A pre-norm transformer layer (RMSNorm, QK-normalised self-attention, MLP).

    The paper's single-stream attention block over the condition tokens
    ``Z^c = [l, z_t, q_t]``: ``Z^c <- Z^c + Attn(RMSNorm(Z^c))``, then
    ``Z^c <- Z^c + MLP(RMSNorm(Z^c))``.
    """

    def __init__(self, dim: int, heads: int, mlp_ratio: int, eps: float, temperature: float) -> None:
        super().__init__()
        self.heads, self.eps = heads, eps
        self.norm1 = nn.RMSNorm(dim, eps=eps)
        self.qkv = nn.Linear(dim, 3 * dim)
        self.out = nn.Linear(dim, dim)
        self.norm2 = nn.RMSNorm(dim, eps=eps)
        self.mlp = nn.Sequential(nn.Linear(dim, mlp_ratio * dim), nn.GELU(), nn.Linear(mlp_ratio * dim, dim))
        self.temperature = nn.Parameter(torch.full((heads,), float(temperature)))

    def forward(self, x: Tensor, mask: Tensor) -> Tensor:
        q, k, v = (split_heads(t, self.heads) for t in self.qkv(self.norm1(x)).chunk(3, dim=-1))
        x = x + self.out(merge_heads(attend(qk_norm(q), qk_norm(k), v, mask, self.temperature)))
        return x + self.mlp(self.norm2(x))
