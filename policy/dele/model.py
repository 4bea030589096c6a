"""The DELE-w0.5 model: condition stream, noise stream, joint masked attention.

Inputs of one sample (features from the frozen encoders, already normalised):
``text`` (T, text_dim) with ``text_mask`` (T,), ``vision`` (N_v, vision_dim)
the current views' tokens z^_t, ``state`` (state_dim,) q_t, and in training
``actions`` A (H, 14) and ``future`` z^_{t+dt} (N_v, vision_dim).

Condition stream. ``l = W_l l^``, ``z_t = W_z z^_t``, ``u_q = W_q q_t``;
``Z^c = [l, z_t, u_q]`` (plus learned positions) passes ``cond_depth``
single-stream self-attention layers. In every joint block::

    gamma_c = 1 + W_adaln t_c + b_adaln,   t_c = TimestepEmbedding(1)
    Q_c = QKNorm(W_q (RMSNorm(Z^c) * gamma_c))
    K_c = QKNorm(W_k (RMSNorm(Z^c) * gamma_c))
    V_c = W_v (RMSNorm(Z^c) * gamma_c)

Noise stream, over ``A^tau = tau A + (1 - tau) eps`` and
``z^tau = tau z^_{t+dt} + (1 - tau) eps'`` (tau ~ U[0, 1], eps ~ N(0, I)),
projected to the hidden size (plus learned positions): the same
construction with ``t = TimestepEmbedding(tau)`` and its own weights. With
``noise_layers = n > 0``, ``Z^n = [A^tau, z^tau]`` first passes n
single-stream self-attention layers of its own (``blocks.NoiseLayer``,
AdaLN-zero on t), as ``Z^c`` passes its ``cond_depth`` layers; their mask
is the block mask's rule on the noise tokens, so the actions never see the
future tokens there either. ``noise_layers = 0`` sends ``Z^n`` straight into
the joint blocks.

Joint attention: ``Q = [Q_c, Q_n]``, ``K = [K_c, K_n]``, ``V = [V_c, V_n]``
under the block mask of ``attention``; each stream then applies its output
projection and MLP, each residual branch scaled by a gate ``W t + b``
(zero-initialised, so every block starts as the identity: AdaLN-zero). The
last block's condition half only gives keys and values.

Heads: ``u_a = W_a(RMSNorm(x_A) * gamma_out)`` (H, 14) and
``o_a = W_o(RMSNorm(x_O) * gamma_out)`` (N_v, vision_dim), ``gamma_out`` from
``t``. The loss these velocities are trained with and their Euler
integration at inference are in ``flow``. For the integration the model
gives the condition stream's per-block keys and values once per chunk
(``encode_condition``: a ``ConditionCache``) and the steps' time
conditioning, which depends on the step count only, once per policy
(``step_schedule``: a ``StepSchedule``). The MLPs use the exact GELU:
torch's tanh approximation took three times as long on this CPU.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor, nn

from .attention import ACTION, CONDITION, FUTURE, SelfAttentionLayer, block_mask, rms_norm
from .blocks import JointBlock, NoiseLayer
from .config import DeleConfig
from .embeddings import TimestepEmbedding


@dataclass
class ConditionCache:
    """The condition stream's per-block keys and values, computed once per chunk.

    Attributes:
        kv: per joint block, (K_c, V_c) each (B, heads, C, head_dim).
        valid: (B, C) bool, False at padded text positions.
        all_valid: no padded position: the action tokens then attend to
            every key, and attention runs without a mask.
        action_mask: (B, 1, H, C + H) mask of the action queries over these
            keys and the action keys, built once per chunk; None when
            ``all_valid``.
    """

    kv: list[tuple[Tensor, Tensor]]
    valid: Tensor
    all_valid: bool = False
    action_mask: Tensor | None = None


@dataclass
class StepSchedule:
    """The noise stream's time conditioning at each Euler step, ``tau_k = k / n``.

    It depends on the step count only, never on the observation, so a
    policy computes it once and reuses it for every chunk: per step k,
    ``t_n = TimestepEmbedding(tau_k)``, each noise layer's and each joint
    block's noise modulation ``W t_n + b`` and the output head's ``gamma_out - 1``.

    The condition stream's modulation, from the constant ``t_c =
    TimestepEmbedding(1)``, is kept with it.

    Attributes:
        taus: (n,) the flow times.
        block_mods: per step, per joint block, the noise half's modulation tuple.
        final: per step, (1, 1, d) ``final_ada(t_n)``.
        condition_mods: per joint block, the condition half's modulation tuple.
        noise_layer_mods: per step, per noise layer (``DeleConfig.noise_layers``),
            its modulation tuple; per step an empty list without noise layers.
    """

    taus: Tensor
    block_mods: list[list[tuple[Tensor, ...]]]
    final: list[Tensor]
    condition_mods: list[tuple[Tensor, ...]]
    noise_layer_mods: list[list[tuple[Tensor, ...]]]

    @property
    def steps(self) -> int:
        return int(self.taus.shape[0])


@dataclass
class ModelOutput:
    """What one joint forward pass gives.

    Attributes:
        action_velocity: (B, H, action_dim), u_a.
        future_velocity: (B, N_v, vision_dim), o_a; None without future tokens.
        condition_kv: the condition stream's per-block (K_c, V_c).
    """

    action_velocity: Tensor
    future_velocity: Tensor | None
    condition_kv: list[tuple[Tensor, Tensor]]


class DeleModel(nn.Module):
    """DELE-w0.5 (see the module docstring for the equations).

    Args:
        cfg: sizes; ``cfg.vision_tokens`` tokens per observation group.
    """

    def __init__(self, cfg: DeleConfig) -> None:
        super().__init__()
        self.cfg = cfg
        d = cfg.hidden
        self.text_proj = nn.Linear(cfg.text_dim, d)
        self.vision_proj = nn.Linear(cfg.vision_dim, d)
        self.state_proj = nn.Linear(cfg.state_dim, d)
        self.action_in = nn.Linear(cfg.action_dim, d)
        self.future_in = nn.Linear(cfg.vision_dim, d)
        self.cond_pos = nn.Parameter(torch.randn(cfg.condition_tokens, d) * 0.02)
        self.action_pos = nn.Parameter(torch.randn(cfg.horizon, d) * 0.02)
        self.future_pos = nn.Parameter(torch.randn(cfg.vision_tokens, d) * 0.02)
        self.time = TimestepEmbedding(d, cfg.mlp_ratio, cfg.timestep_scale)
        temp = cfg.qk_temperature if cfg.qk_temperature is not None else math.sqrt(cfg.head_dim)
        self.cond_layers = nn.ModuleList(
            SelfAttentionLayer(d, cfg.heads, cfg.mlp_ratio, cfg.norm_eps, temp) for _ in range(cfg.cond_depth)
        )
        self.blocks = nn.ModuleList(JointBlock(cfg, last=i == cfg.depth - 1) for i in range(cfg.depth))
        self.final_ada = nn.Linear(d, d)
        self.action_head = nn.Linear(d, cfg.action_dim)
        self.future_head = nn.Linear(d, cfg.vision_dim)
        for layer in (self.final_ada, self.action_head, self.future_head):
            nn.init.zeros_(layer.weight)
            nn.init.zeros_(layer.bias)
        # built last: the other weights' random initialisation is the same with or without them
        self.noise_layers = nn.ModuleList(NoiseLayer(cfg) for _ in range(cfg.noise_layers))

    # -- tokens --

    def _condition_time(self, ref: Tensor) -> Tensor:
        """t_c = TimestepEmbedding(1), (1, d)."""
        return self.time(torch.ones(1, dtype=ref.dtype, device=ref.device))

    def embed_condition(self, text: Tensor, text_mask: Tensor, vision: Tensor, state: Tensor) -> tuple[Tensor, Tensor]:
        """Project and fuse the condition tokens: ``(Z^c (B, C, d), valid (B, C))``."""
        b = vision.shape[0]
        x = torch.cat([self.text_proj(text), self.vision_proj(vision), self.state_proj(state)[:, None]], dim=1)
        x = x + self.cond_pos
        valid = torch.cat(
            [text_mask.bool(), torch.ones(b, x.shape[1] - text.shape[1], dtype=torch.bool, device=x.device)], dim=1
        )
        mask = valid[:, None, None, :]
        for layer in self.cond_layers:
            x = layer(x, mask)
        return x, valid

    def _noise_tokens(self, actions_tau: Tensor, future_tau: Tensor | None) -> tuple[Tensor, Tensor]:
        x = self.action_in(actions_tau) + self.action_pos
        groups = [torch.full((actions_tau.shape[1],), ACTION)]
        if future_tau is not None:
            x = torch.cat([x, self.future_in(future_tau) + self.future_pos], dim=1)
            groups.append(torch.full((future_tau.shape[1],), FUTURE))
        return x, torch.cat(groups).to(x.device)

    def _noise_stream(self, x_n: Tensor, t_n: Tensor | None, mask: Tensor | None, mods=None) -> Tensor:
        """The noise tokens through the noise stream's own layers (``mods``: their precomputed modulation)."""
        mods = [None] * len(self.noise_layers) if mods is None else mods
        for layer, mod_n in zip(self.noise_layers, mods, strict=True):
            x_n = layer(x_n, t_n, mask, mod_n=mod_n)
        return x_n

    def _heads(self, x_n: Tensor, t_n: Tensor, horizon: int) -> tuple[Tensor, Tensor | None]:
        h = rms_norm(x_n, self.cfg.norm_eps) * (1.0 + self.final_ada(t_n)[:, None, :])
        u_a = self.action_head(h[:, :horizon])
        o_a = self.future_head(h[:, horizon:]) if x_n.shape[1] > horizon else None
        return u_a, o_a

    # -- passes --

    def forward(
        self,
        text: Tensor,
        text_mask: Tensor,
        vision: Tensor,
        state: Tensor,
        actions_tau: Tensor,
        tau: Tensor,
        future_tau: Tensor | None = None,
    ) -> ModelOutput:
        """The joint (uncached) pass over condition and noise tokens.

        Args:
            text (B, T, text_dim), text_mask (B, T), vision (B, N_v, vision_dim),
            state (B, state_dim): the condition.
            actions_tau: (B, H, action_dim) noised actions A^tau.
            tau: (B,) flow times.
            future_tau: (B, N_v, vision_dim) noised future latents z^tau, or
                None to leave the future tokens out (inference).
        """
        x_c, valid = self.embed_condition(text, text_mask, vision, state)
        x_n, groups_n = self._noise_tokens(actions_tau, future_tau)
        groups = torch.cat([torch.full((x_c.shape[1],), CONDITION, device=x_c.device), groups_n])
        mask = block_mask(
            groups,
            groups,
            torch.cat([valid, torch.ones_like(groups_n, dtype=torch.bool).expand(valid.shape[0], -1)], dim=1),
        )
        t_c, t_n = self._condition_time(x_c), self.time(tau)
        if len(self.noise_layers):
            x_n = self._noise_stream(x_n, t_n, block_mask(groups_n, groups_n))
        kv = []
        for block in self.blocks:
            x_c, x_n, kv_c = block(x_c, t_c, x_n, t_n, mask)
            kv.append(kv_c)
        u_a, o_a = self._heads(x_n, t_n, actions_tau.shape[1])
        return ModelOutput(u_a, o_a, kv)

    def encode_condition(
        self, text: Tensor, text_mask: Tensor, vision: Tensor, state: Tensor, schedule: StepSchedule | None = None
    ) -> ConditionCache:
        """Run the condition stream once: its per-block keys and values (time modulation from ``schedule``)."""
        x_c, valid = self.embed_condition(text, text_mask, vision, state)
        t_c = self._condition_time(x_c) if schedule is None else None
        mods = [None] * len(self.blocks) if schedule is None else schedule.condition_mods
        mask = valid[:, None, None, :]
        kv = []
        for block, mod_c in zip(self.blocks, mods, strict=True):
            x_c, kv_c = block.condition(x_c, t_c, mask, mod_c=mod_c)
            kv.append(kv_c)
        cache = ConditionCache(kv, valid, all_valid=bool(valid.all()))
        if not cache.all_valid:
            cache.action_mask = self._action_key_mask(cache, self.cfg.horizon)
        return cache

    def step_schedule(self, steps: int, dtype: torch.dtype | None = None) -> StepSchedule:
        """The ``StepSchedule`` of ``steps`` Euler steps (weights as they are now)."""
        ref = self.final_ada.weight
        taus = torch.arange(steps, dtype=dtype or ref.dtype, device=ref.device) / steps
        t_n = self.time(taus)  # (n, d)
        per_block = [block.noise.modulation(t_n) for block in self.blocks]  # each: tuple of (n, 1, d)
        block_mods = [[tuple(m[k : k + 1] for m in mods) for mods in per_block] for k in range(steps)]
        final = self.final_ada(t_n)[:, None, :]
        t_c = self._condition_time(ref)
        condition_mods = [block.cond.modulation(t_c) for block in self.blocks]
        per_layer = [layer.stream.modulation(t_n) for layer in self.noise_layers]
        layer_mods = [[tuple(m[k : k + 1] for m in mods) for mods in per_layer] for k in range(steps)]
        return StepSchedule(taus, block_mods, [final[k : k + 1] for k in range(steps)], condition_mods, layer_mods)

    def scheduled_velocity(self, cache: ConditionCache, actions_tau: Tensor, schedule: StepSchedule, k: int) -> Tensor:
        """``action_velocity`` at step k of ``schedule`` (the time conditioning precomputed)."""
        x_n = self.action_in(actions_tau) + self.action_pos
        if len(self.noise_layers):  # action tokens only: every one attends to every other
            x_n = self._noise_stream(x_n, None, None, schedule.noise_layer_mods[k])
        for block, kv_c, mod_n in zip(self.blocks, cache.kv, schedule.block_mods[k], strict=True):
            x_n = block.noise_step(x_n, None, kv_c, cache.action_mask, mod_n=mod_n)
        return self.action_head(rms_norm(x_n, self.cfg.norm_eps) * (1.0 + schedule.final[k]))

    def _action_key_mask(self, cache: ConditionCache, horizon: int) -> Tensor:
        """(B, 1, H, C + H) mask of the action queries over the cached condition keys and the action keys."""
        groups_n = torch.full((horizon,), ACTION, device=cache.valid.device)
        key_groups = torch.cat([torch.full((cache.valid.shape[1],), CONDITION, device=cache.valid.device), groups_n])
        key_valid = torch.cat(
            [cache.valid, torch.ones(cache.valid.shape[0], horizon, dtype=torch.bool, device=cache.valid.device)],
            dim=1,
        )
        return block_mask(groups_n, key_groups, key_valid)

    def action_velocity(self, cache: ConditionCache, actions_tau: Tensor, tau: Tensor) -> Tensor:
        """u_a from the cached condition and the action tokens only: (B, H, action_dim)."""
        x_n, _ = self._noise_tokens(actions_tau, None)
        mask = self._action_key_mask(cache, actions_tau.shape[1])
        t_n = self.time(tau)
        if len(self.noise_layers):
            x_n = self._noise_stream(x_n, t_n, None)
        for block, kv_c in zip(self.blocks, cache.kv, strict=True):
            x_n = block.noise_step(x_n, t_n, kv_c, mask)
        return self._heads(x_n, t_n, actions_tau.shape[1])[0]
