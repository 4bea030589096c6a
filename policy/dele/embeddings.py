"""The paper's timestep embedding.

For a scalar tau, an embedding size d and ``k = floor(d / 2)``::

    t~[j] = cos(tau * 10000^(-j / k))            0 <= j < k
    t~[j] = sin(tau * 10000^(-(j - k) / k))      k <= j < 2k
    t~[d - 1] = 0                                d odd

then ``t = FNN(t~)``, a two-layer MLP d -> mlp_ratio * d -> d (SiLU between).

The flow time tau lies in [0, 1], where these frequencies barely resolve it
(the fastest turns once per 2 pi), so ``TimestepEmbedding`` multiplies tau by
``scale`` (default 1000; docs/policy.md) before ``sinusoidal_embedding``;
the formula itself is the paper's.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn


def sinusoidal_embedding(tau: Tensor, dim: int) -> Tensor:
    """The paper's frequency encoding ``t~`` of ``tau``.

    Args:
        tau: (...) times (any real values; no scaling here).
        dim: d, the embedding size (odd allowed: the last entry is 0).

    Returns:
        (..., dim) tensor of tau's dtype (float32 for integer input).
    """
    tau = torch.as_tensor(tau)
    if not tau.is_floating_point():
        tau = tau.float()
    k = dim // 2
    j = torch.arange(k, dtype=torch.float64, device=tau.device)
    freqs = (10000.0 ** (-j / k) if k else j).to(tau.dtype)
    args = tau[..., None] * freqs
    out = torch.cat([torch.cos(args), torch.sin(args)], dim=-1)
    if dim % 2:
        out = torch.cat([out, out.new_zeros(out.shape[:-1] + (1,))], dim=-1)
    return out


class TimestepEmbedding(nn.Module):
    """``t = FNN(sinusoidal_embedding(scale * tau, dim))``.

    Args:
        dim: d, size of the embedding and of the MLP's output.
        mlp_ratio: the MLP's inner width is ``mlp_ratio * dim``.
        scale: multiplies tau before the frequency encoding.
    """

    def __init__(self, dim: int, mlp_ratio: int = 4, scale: float = 1000.0) -> None:
        super().__init__()
        self.dim = dim
        self.scale = float(scale)
        self.mlp = nn.Sequential(nn.Linear(dim, mlp_ratio * dim), nn.SiLU(), nn.Linear(mlp_ratio * dim, dim))

    def forward(self, tau: Tensor) -> Tensor:
        """(B,) times -> (B, dim) embeddings."""
        weight = self.mlp[0].weight
        freq = sinusoidal_embedding(tau.to(weight.dtype) * self.scale, self.dim)
        return self.mlp(freq)
