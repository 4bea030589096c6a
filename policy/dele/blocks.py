"""The layers of the two streams: each stream's half of a joint block, and the noise stream's own layer.

``StreamLayer`` is one stream's AdaLN-zero transformer layer, split around
its attention so that two streams can share one::

    h = RMSNorm(x) * gamma_1                       (Q, K, V from h, QK-normalised)
    x <- x + g_1 * W_out(o)                         (o: the attention's output)
    x <- x + g_2 * MLP(RMSNorm(x) * gamma_2)
    [gamma_1 - 1, g_1, gamma_2 - 1, g_2] = W t + b  (zero-initialised)

``JointBlock`` runs a condition and a noise ``StreamLayer`` under one masked
attention over both streams' tokens. ``NoiseLayer`` runs one ``StreamLayer``
over the noise tokens alone, before the joint blocks: the noise stream's
single-stream self-attention, as the condition stream has its own.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

from .attention import attend, merge_heads, qk_norm, rms_norm, split_heads
from .config import DeleConfig


class StreamLayer(nn.Module):
    """One stream's half of a joint block.

    ``qkv`` gives the stream's (QK-normalised) queries, keys and values from
    ``RMSNorm(x) * gamma_1``; ``post`` adds ``g_1 * W_out(o)`` and
    ``g_2 * MLP(RMSNorm(x) * gamma_2)``. Modulation ``[gamma_1 - 1, g_1,
    gamma_2 - 1, g_2] = W t + b`` (zero-initialised). ``pre_only`` keeps only
    ``qkv`` (the last block's condition half, whose output nobody reads).
    """

    def __init__(self, dim: int, heads: int, mlp_ratio: int, eps: float, pre_only: bool = False) -> None:
        super().__init__()
        self.heads, self.eps, self.pre_only = heads, eps, pre_only
        self.ada = nn.Linear(dim, dim if pre_only else 4 * dim)
        nn.init.zeros_(self.ada.weight)
        nn.init.zeros_(self.ada.bias)
        self.qkv_proj = nn.Linear(dim, 3 * dim)
        if not pre_only:
            self.out = nn.Linear(dim, dim)
            self.mlp = nn.Sequential(nn.Linear(dim, mlp_ratio * dim), nn.GELU(), nn.Linear(mlp_ratio * dim, dim))

    def modulation(self, t: Tensor) -> tuple[Tensor, ...]:
        """(B, d) embedding -> per-token modulation vectors, each (B, 1, d)."""
        return tuple(m[:, None, :] for m in self.ada(t).chunk(1 if self.pre_only else 4, dim=-1))

    def qkv(self, x: Tensor, mod: tuple[Tensor, ...]) -> tuple[Tensor, Tensor, Tensor]:
        h = rms_norm(x, self.eps) * (1.0 + mod[0])
        q, k, v = (split_heads(t, self.heads) for t in self.qkv_proj(h).chunk(3, dim=-1))
        return qk_norm(q), qk_norm(k), v

    def post(self, x: Tensor, mod: tuple[Tensor, ...], o: Tensor) -> Tensor:
        _, gate1, scale2, gate2 = mod
        x = x + gate1 * self.out(merge_heads(o))
        return x + gate2 * self.mlp(rms_norm(x, self.eps) * (1.0 + scale2))


class JointBlock(nn.Module):
    """Condition and noise halves sharing one masked attention (and its per-head temperature)."""

    def __init__(self, cfg: DeleConfig, last: bool) -> None:
        super().__init__()
        d = cfg.hidden
        self.cond = StreamLayer(d, cfg.heads, cfg.mlp_ratio, cfg.norm_eps, pre_only=last)
        self.noise = StreamLayer(d, cfg.heads, cfg.mlp_ratio, cfg.norm_eps)
        temp = cfg.qk_temperature if cfg.qk_temperature is not None else math.sqrt(cfg.head_dim)
        self.temperature = nn.Parameter(torch.full((cfg.heads,), float(temp)))

    def forward(self, x_c: Tensor, t_c: Tensor, x_n: Tensor, t_n: Tensor, mask: Tensor):
        """Joint pass over ``[x_c, x_n]`` with the full mask; returns ``(x_c', x_n', (K_c, V_c))``."""
        mod_c, mod_n = self.cond.modulation(t_c), self.noise.modulation(t_n)
        qc, kc, vc = self.cond.qkv(x_c, mod_c)
        qn, kn, vn = self.noise.qkv(x_n, mod_n)
        o = attend(torch.cat([qc, qn], 2), torch.cat([kc, kn], 2), torch.cat([vc, vn], 2), mask, self.temperature)
        n_c = x_c.shape[1]
        x_c = None if self.cond.pre_only else self.cond.post(x_c, mod_c, o[:, :, :n_c])
        return x_c, self.noise.post(x_n, mod_n, o[:, :, n_c:]), (kc, vc)

    def condition(self, x_c: Tensor, t_c: Tensor | None, mask: Tensor, mod_c=None):
        """Condition half alone (its queries see only condition keys); returns ``(x_c', (K_c, V_c))``.

        ``mod_c``, when given, is ``self.cond.modulation(t_c)`` computed beforehand (``StepSchedule``).
        """
        mod_c = self.cond.modulation(t_c) if mod_c is None else mod_c
        qc, kc, vc = self.cond.qkv(x_c, mod_c)
        x_c = None if self.cond.pre_only else self.cond.post(x_c, mod_c, attend(qc, kc, vc, mask, self.temperature))
        return x_c, (kc, vc)

    def noise_step(
        self, x_n: Tensor, t_n: Tensor | None, kv_c: tuple[Tensor, Tensor], mask: Tensor | None, mod_n=None
    ) -> Tensor:
        """Noise half against cached condition keys/values; mask is (.., S_n, S_c + S_n), or None (all keys).

        ``mod_n``, when given, is ``self.noise.modulation(t_n)`` computed beforehand (``StepSchedule``).
        """
        mod_n = self.noise.modulation(t_n) if mod_n is None else mod_n
        qn, kn, vn = self.noise.qkv(x_n, mod_n)
        kc, vc = kv_c
        o = attend(qn, torch.cat([kc, kn], 2), torch.cat([vc, vn], 2), mask, self.temperature)
        return self.noise.post(x_n, mod_n, o)


class NoiseLayer(nn.Module):
    """The noise stream's own self-attention layer, ahead of the joint blocks.

    A ``StreamLayer`` whose queries, keys and values are the noise tokens
    ``[A^tau, z^tau]`` only, modulated by ``t = TimestepEmbedding(tau)``:
    ``x <- x + g_1 W_out Attn(RMSNorm(x) gamma_1)``, then
    ``x <- x + g_2 MLP(RMSNorm(x) gamma_2)``. The mask is the block mask's
    rule on these tokens (action -> action; future -> action, future), so
    the action outputs do not depend on the future tokens, and dropping them
    at inference leaves the actions unchanged. Zero-initialised modulation:
    the layer starts as the identity.
    """

    def __init__(self, cfg: DeleConfig) -> None:
        super().__init__()
        self.stream = StreamLayer(cfg.hidden, cfg.heads, cfg.mlp_ratio, cfg.norm_eps)
        temp = cfg.qk_temperature if cfg.qk_temperature is not None else math.sqrt(cfg.head_dim)
        self.temperature = nn.Parameter(torch.full((cfg.heads,), float(temp)))

    def forward(self, x_n: Tensor, t_n: Tensor | None, mask: Tensor | None, mod_n=None) -> Tensor:
        """(B, S_n, d) noise tokens -> the same, refined; mask (.., S_n, S_n) or None (all keys).

        ``mod_n``, when given, is ``self.stream.modulation(t_n)`` computed beforehand (``StepSchedule``).
        """
        mod_n = self.stream.modulation(t_n) if mod_n is None else mod_n
        q, k, v = self.stream.qkv(x_n, mod_n)
        return self.stream.post(x_n, mod_n, attend(q, k, v, mask, self.temperature))
