"""Flow matching for DELE-w0.5: the training loss and Euler inference.

The noise stream of ``model.DeleModel`` sees the noised actions and future
latents ``A^tau = tau A + (1 - tau) eps`` and
``z^tau = tau z^_{t+dt} + (1 - tau) eps'`` (tau ~ U[0, 1], eps, eps' ~ N(0, I))
and predicts their velocities u_a (H, 14) and o_a (N_v, vision_dim).
Loss (``flow_matching_loss``), m the action mask (B, H)::

    L_a = sum_{b,h,k} m_bh (u_a - (A - eps))^2_bhk / (action_dim * sum_{b,h} m_bh)
    L_o = mean_{b,n,c} (o_a - (sg(z^_{t+dt}) - eps'))^2_bnc
    L = L_a + lambda L_o

means per element over the batch, where the paper writes squared norms (sums
over a sample's H * action_dim and N_v * vision_dim numbers): this lambda is
the paper's times ``N_v * vision_dim / (H * action_dim)`` (docs/policy.md).

Inference (``sample_actions``): ``A <- A + (1 / n) u_a(A, tau_k)``,
``tau_k = k / n``, k = 0..n-1, from ``A = eps`` at tau = 0 to data at tau = 1,
action tokens only. With ``cache=True`` the condition stream runs once and its
per-block keys and values are reused at every step (``model.ConditionCache``),
and the steps' time conditioning, which depends on the step count only, is
computed once per policy (``model.StepSchedule``). With ``guidance`` (real-time
chunking, ``rtc``) each step's velocity is ``guidance.velocity``'s instead.
"""

from __future__ import annotations

import torch
from torch import Tensor

from .model import DeleModel, StepSchedule
from .rtc import PrefixGuidance


def flow_matching_loss(
    model: DeleModel, batch: dict[str, Tensor], lambda_o: float | None = None, generator: torch.Generator | None = None
) -> tuple[Tensor, dict[str, float]]:
    """``L = L_a + lambda L_o`` on one batch (see the module docstring).

    Args:
        batch: ``text``, ``text_mask``, ``vision``, ``state``, ``actions``
            (B, H, A), ``action_mask`` (B, H) bool (False = padded step past
            the episode's end: left out of L_a), ``future`` (B, N_v, C).
        lambda_o: weight of L_o (default ``model.cfg.lambda_o``); exactly 0
            leaves L_o out of the graph's loss (L = L_a, bit for bit).
        generator: for tau and epsilon.

    Returns:
        ``(loss, {"loss", "loss_a", "loss_o"})``.
    """
    lam = model.cfg.lambda_o if lambda_o is None else float(lambda_o)
    actions, future = batch["actions"], batch["future"].detach()  # the future latent target: stop-gradient
    b = actions.shape[0]
    tau = torch.rand(b, generator=generator, dtype=actions.dtype).to(actions.device)
    eps_a = _randn_like(actions, generator)
    eps_z = _randn_like(future, generator)
    tb = tau[:, None, None]
    out = model(
        batch["text"],
        batch["text_mask"],
        batch["vision"],
        batch["state"],
        tb * actions + (1 - tb) * eps_a,
        tau,
        tb * future + (1 - tb) * eps_z,
    )
    mask = batch["action_mask"].to(actions.dtype)[:, :, None]
    n_valid = mask.sum() * actions.shape[-1]
    loss_a = (mask * (out.action_velocity - (actions - eps_a)) ** 2).sum() / n_valid.clamp_min(1.0)
    loss_o = ((out.future_velocity - (future - eps_z)) ** 2).mean()
    loss = loss_a if lam == 0.0 else loss_a + lam * loss_o
    return loss, {"loss": loss.item(), "loss_a": loss_a.item(), "loss_o": loss_o.item()}


def _randn_like(x: Tensor, generator: torch.Generator | None) -> Tensor:
    """N(0, I) of x's shape, drawn on the CPU (the same numbers on any device)."""
    return torch.randn(x.shape, generator=generator, dtype=x.dtype).to(x.device)


@torch.no_grad()
def sample_actions(
    model: DeleModel,
    text: Tensor,
    text_mask: Tensor,
    vision: Tensor,
    state: Tensor,
    steps: int | None = None,
    cache: bool = True,
    noise: Tensor | None = None,
    generator: torch.Generator | None = None,
    future_tokens: Tensor | None = None,
    schedule: StepSchedule | None = None,
    guidance: PrefixGuidance | None = None,
) -> Tensor:
    """Euler integration of u_a from tau = 0 (noise) to tau = 1: normalised actions (B, H, A).

    Args:
        steps: Euler steps (default ``model.cfg.euler_steps``).
        cache: compute the condition stream's keys and values once and reuse
            them (False: the joint pass at every step, for benchmarks and tests).
        noise: the starting A at tau = 0 (default drawn from ``generator``).
        future_tokens: uncached path only: (B, N_v, C) future latents kept in
            the sequence at every step; by the block mask they leave the
            actions unchanged (a test of that).
        schedule: the cached path's time conditioning (``model.step_schedule``;
            computed here when None); its step count wins over ``steps``.
        guidance: steer the sample towards a prefix (``rtc.PrefixGuidance``);
            None: plain Euler steps. Its ``vjp`` mode needs inputs (and a
            ``schedule``, when given) made outside ``torch.inference_mode``.
    """
    cfg = model.cfg
    n = cfg.euler_steps if steps is None else int(steps)
    b = vision.shape[0]
    shape = (b, cfg.horizon, cfg.action_dim)
    if noise is None:
        noise = torch.randn(shape, generator=generator, dtype=vision.dtype).to(vision.device)
    if future_tokens is not None and cache:
        raise ValueError("future_tokens is for the uncached path (cache=False)")
    x = noise
    if cache:
        schedule = model.step_schedule(n, x.dtype) if schedule is None else schedule
        cond = model.encode_condition(text, text_mask, vision, state, schedule)
        n = schedule.steps
        for k in range(n):
            if guidance is None:
                x = x + model.scheduled_velocity(cond, x, schedule, k) / n
            else:
                x = x + guidance.velocity(lambda a, k=k: model.scheduled_velocity(cond, a, schedule, k), x, k / n) / n
        return x
    for k in range(n):
        tau = torch.full((b,), k / n, dtype=x.dtype, device=x.device)
        if guidance is None:
            x = x + model(text, text_mask, vision, state, x, tau, future_tokens).action_velocity / n
        else:
            velocity = lambda a, tau=tau: model(text, text_mask, vision, state, a, tau, future_tokens).action_velocity  # noqa: E731
            x = x + guidance.velocity(velocity, x, k / n) / n
    return x
