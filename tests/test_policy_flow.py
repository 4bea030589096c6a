"""Tests of dele.flow: the flow-matching loss and Euler sampling (cached and uncached, the step schedule, the noise)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from dele.data import ChunkDataset, compute_stats
from dele.flow import flow_matching_loss, sample_actions
from dele.model import DeleModel
from dele.normalize import decode_actions
from dele.synthetic import synthetic_cache
from dele.train import collate
from float_helpers import float_tol
from policy_helpers import (
    condition_inputs,
    flat_kv,
    model_setup,
    model_terms,
    randomized_model,
    tiny_config,
)

from dele_wbc.actions import ActionChunk, ActionSpec


@pytest.fixture(scope="module")
def setup():
    return model_setup()


@torch.no_grad()
def test_inference_with_and_without_future_tokens_is_the_same(setup):
    cfg, model, cond, _, future, _ = setup
    noise = torch.randn(3, cfg.horizon, cfg.action_dim, generator=torch.Generator().manual_seed(2))
    without = sample_actions(model, *cond, noise=noise, cache=False)
    with_future = sample_actions(model, *cond, noise=noise, cache=False, future_tokens=future)
    # more keys (masked) change the attention kernel's blocking, not the exact result
    tol = cfg.euler_steps * float_tol(without, with_future, terms=model_terms(cfg))
    assert torch.allclose(without, with_future, atol=tol, rtol=0)


@torch.no_grad()
def test_cached_and_uncached_inference_agree(setup):
    cfg, model, cond, _, _, _ = setup
    noise = torch.randn(3, cfg.horizon, cfg.action_dim, generator=torch.Generator().manual_seed(3))
    cached = sample_actions(model, *cond, noise=noise, cache=True)
    uncached = sample_actions(model, *cond, noise=noise, cache=False)
    assert cached.abs().max() > 0.5  # the velocity field is far from zero: a real comparison
    # each Euler step adds one velocity's rounding error
    tol = cfg.euler_steps * float_tol(cached, uncached, terms=model_terms(cfg))
    assert torch.allclose(cached, uncached, atol=tol, rtol=0)
    # the cache is the condition stream: computed once, equal to the joint pass's keys and values
    cache = model.encode_condition(*cond)
    joint = model(*cond, noise, torch.zeros(3), None)
    for x, y in zip([t for kv in cache.kv for t in kv], flat_kv(joint), strict=True):
        assert torch.allclose(x, y, atol=float_tol(x, y, terms=model_terms(cfg)), rtol=0)


@torch.no_grad()
def test_euler_steps_integrate_from_noise(setup):
    cfg, model, cond, _, _, _ = setup
    noise = torch.randn(3, cfg.horizon, cfg.action_dim, generator=torch.Generator().manual_seed(4))
    one = sample_actions(model, *cond, noise=noise, steps=1)
    cache = model.encode_condition(*cond)
    # the step schedule's time conditioning is computed for one row, not three: float32 rounding only
    direct = noise + model.action_velocity(cache, noise, torch.zeros(3))
    assert torch.allclose(one, direct, atol=float_tol(one, direct, terms=model_terms(cfg)), rtol=0)
    assert sample_actions(model, *cond, noise=noise).shape == (3, cfg.horizon, cfg.action_dim)


def _batch(cfg, n=8):
    cache = synthetic_cache(cfg, episodes=2, frames=24, seed=0)
    ds = ChunkDataset(cache, compute_stats(cache, cfg), cfg)
    return collate([ds[i] for i in np.linspace(0, len(ds) - 1, n).astype(int)], torch.device("cpu"))


def _eval_loss(model, batch, draws=8):
    with torch.no_grad():
        return float(
            np.mean(
                [
                    flow_matching_loss(model, batch, generator=torch.Generator().manual_seed(100 + i))[0]
                    for i in range(draws)
                ]
            )
        )


def test_loss_falls_tenfold_overfitting_a_batch_of_8():
    torch.manual_seed(0)
    cfg = tiny_config(hidden=64, heads=4, mlp_ratio=2, horizon=16, vision_grid=(1, 1), vision_dim=32, text_tokens=1)
    batch = _batch(cfg)
    model = DeleModel(cfg)
    before = _eval_loss(model, batch)
    opt = torch.optim.AdamW(model.parameters(), lr=3e-3)
    g = torch.Generator().manual_seed(0)
    for _ in range(300):  # fresh tau and epsilon every step
        loss, _ = flow_matching_loss(model, batch, generator=g)
        opt.zero_grad()
        loss.backward()
        opt.step()
    after = _eval_loss(model, batch)
    assert after < before / 10, (before, after)


def test_lambda_zero_weights_l_o_exactly_zero():
    cfg = tiny_config(lambda_o=0.0)
    model = randomized_model(cfg).train()
    batch = _batch(cfg)
    loss, logs = flow_matching_loss(model, batch, generator=torch.Generator().manual_seed(0))
    assert logs["loss_o"] > 0 and loss.item() == logs["loss_a"]
    loss.backward()
    for p in (model.future_head.weight, model.future_in.weight):  # no gradient reaches the future stream
        assert p.grad is None or not p.grad.any()
    # with lambda > 0 the same draw adds lambda * L_o and trains the future head
    model.zero_grad(set_to_none=True)
    loss2, logs2 = flow_matching_loss(model, batch, lambda_o=0.5, generator=torch.Generator().manual_seed(0))
    want = logs["loss_a"] + 0.5 * logs["loss_o"]  # float32 L_a + lambda L_o: a product and a sum, rounded
    assert loss2.item() == pytest.approx(want, rel=0, abs=float_tol(np.float32(want), terms=2))
    loss2.backward()
    assert model.future_head.weight.grad.abs().max() > 0


def test_padded_steps_are_left_out_of_l_a_and_the_future_target_has_no_gradient():
    cfg = tiny_config()
    model = randomized_model(cfg).train()
    batch = _batch(cfg)
    batch["action_mask"][:, -3:] = False
    batch["action_mask"][0, :] = True
    loss, logs = flow_matching_loss(model, batch, generator=torch.Generator().manual_seed(1))
    # the same draws by hand: tau, then eps for the actions, then for the future
    g = torch.Generator().manual_seed(1)
    a, z = batch["actions"], batch["future"]
    tau = torch.rand(a.shape[0], generator=g)
    eps_a, eps_z = torch.randn(a.shape, generator=g), torch.randn(z.shape, generator=g)
    t = tau[:, None, None]
    with torch.no_grad():
        out = model(
            batch["text"],
            batch["text_mask"],
            batch["vision"],
            batch["state"],
            t * a + (1 - t) * eps_a,
            tau,
            t * z + (1 - t) * eps_z,
        )
    residual = ((out.action_velocity - (a - eps_a)) ** 2)[batch["action_mask"]]
    future_residual = (out.future_velocity - (z - eps_z)) ** 2
    # the same model pass (bit for bit), then a mean of n non-negative squares summed in another order
    assert logs["loss_a"] == pytest.approx(
        residual.mean().item(), rel=0, abs=float_tol(residual.mean(), terms=a.numel() + 2)
    )
    assert logs["loss_o"] == pytest.approx(
        future_residual.mean().item(), rel=0, abs=float_tol(future_residual.mean(), terms=z.numel() + 2)
    )
    future = batch["future"].clone().requires_grad_(True)
    loss, _ = flow_matching_loss(model, dict(batch, future=future))
    loss.backward()
    assert future.grad is None  # stop-gradient on the future latent target


@pytest.mark.parametrize("randomize", [False, True])
def test_inference_gives_a_strict_valid_chunk(randomize):
    cfg = tiny_config(horizon=60, text_tokens=1)
    cache = synthetic_cache(cfg, episodes=2, frames=24)
    stats = compute_stats(cache, cfg)
    model = randomized_model(cfg) if randomize else DeleModel(cfg).eval()
    text, mask, vision, state = condition_inputs(cfg, batch=1, pad_text=False)
    y = sample_actions(model, text, mask, vision, state, generator=torch.Generator().manual_seed(0))
    actions = decode_actions(
        y[0], stats.actions, cfg.gripper_dims, cfg.gripper_threshold, clamp=cfg.clamp_to_data_range
    )
    assert actions.shape == (60, 14)
    assert set(np.unique(actions[:, list(cfg.gripper_dims)])) <= {0.0, 1.0}
    chunk = ActionChunk.from_array(actions, ActionSpec(strict_gripper=True))
    assert chunk.deltas.shape == (60, 2, 6)


@torch.no_grad()
def test_step_schedule_is_the_time_conditioning_of_each_step(setup):
    cfg, model, cond, _, _, _ = setup
    schedule = model.step_schedule(4)
    assert schedule.steps == 4 and schedule.taus.tolist() == [0.0, 0.25, 0.5, 0.75]
    cache = model.encode_condition(*cond)
    assert not cache.all_valid  # padded text: the action queries' mask is built once per chunk
    assert cache.action_mask.shape == (3, 1, cfg.horizon, cache.valid.shape[1] + cfg.horizon)
    scheduled = model.encode_condition(*cond, schedule=schedule)  # t_c's modulation precomputed
    terms = model_terms(cfg)
    for x, y in zip([t for kv in cache.kv for t in kv], [t for kv in scheduled.kv for t in kv], strict=True):
        assert torch.allclose(x, y, atol=float_tol(x, y, terms=terms), rtol=0)
    x = torch.randn(3, cfg.horizon, cfg.action_dim, generator=torch.Generator().manual_seed(5))
    for k in range(4):
        direct = model.action_velocity(cache, x, torch.full((3,), k / 4))
        scheduled_k = model.scheduled_velocity(cache, x, schedule, k)  # one row's conditioning, not three
        assert torch.allclose(scheduled_k, direct, atol=float_tol(scheduled_k, direct, terms=terms), rtol=0)
    # a schedule passed in is used as is, and its step count wins
    noise = torch.randn(3, cfg.horizon, cfg.action_dim, generator=torch.Generator().manual_seed(6))
    a = sample_actions(model, *cond, noise=noise, steps=4)
    b = sample_actions(model, *cond, noise=noise, steps=9, schedule=schedule)
    assert torch.equal(a, b)  # the same schedule and kernels: bit for bit


@torch.no_grad()
def test_unpadded_condition_attends_without_a_mask():
    cfg = tiny_config(text_tokens=1)
    model = randomized_model(cfg)
    text, mask, vision, state = condition_inputs(cfg, batch=2)
    cache = model.encode_condition(text, torch.ones_like(mask), vision, state)
    assert cache.all_valid and cache.action_mask is None
    noise = torch.randn(2, cfg.horizon, cfg.action_dim, generator=torch.Generator().manual_seed(7))
    cached = sample_actions(model, text, torch.ones_like(mask), vision, state, noise=noise)
    uncached = sample_actions(model, text, torch.ones_like(mask), vision, state, noise=noise, cache=False)
    tol = cfg.euler_steps * float_tol(cached, uncached, terms=model_terms(cfg))
    assert torch.allclose(cached, uncached, atol=tol, rtol=0)
