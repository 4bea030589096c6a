"""Tests of dele.model: the block mask's consequences on the joint pass (condition, actions, future, padding),
with and without the noise stream's own layer."""

from __future__ import annotations

import dataclasses

import pytest
import torch
from dele.config import DeleConfig
from dele.model import DeleModel
from float_helpers import float_tol
from policy_helpers import flat_kv, model_setup, model_terms, randomized_model, tiny_config


@pytest.fixture(scope="module")
def setup():
    return model_setup()


def _max_diff(a, b):
    return max((x - y).abs().max().item() for x, y in zip(a, b, strict=True))


@torch.no_grad()
def test_perturbing_action_or_future_tokens_leaves_the_condition_unchanged(setup):
    cfg, model, cond, actions, future, tau = setup
    base = model(*cond, actions, tau, future)
    for a, z in ((actions + 3.0 * torch.randn_like(actions), future), (actions, future * 4.0 - 1.0)):
        out = model(*cond, a, tau, z)
        # same shapes and kernels, the changed tokens only ever weighted by an exact 0: bit for bit
        assert _max_diff(flat_kv(base), flat_kv(out)) == 0.0
    # and the condition does reach the actions (the test above is not vacuous)
    other = model(cond[0], cond[1], cond[2] + 1.0, cond[3], actions, tau, future)
    assert (other.action_velocity - base.action_velocity).abs().max() > 1e-3
    assert (model(*cond, actions + 1.0, tau, future).future_velocity - base.future_velocity).abs().max() > 1e-3


def assert_actions_blind_to_the_future(cfg, model, cond, actions, future, tau):
    """Perturbed future tokens leave the actions bit for bit and move the future's
    velocity; the future left out (inference) gives the same actions to rounding.
    Returns the unperturbed output."""
    base = model(*cond, actions, tau, future)
    out = model(*cond, actions, tau, future + 5.0 * torch.randn_like(future))
    assert torch.equal(out.action_velocity, base.action_velocity)  # masked keys, same kernels: bit for bit
    assert (out.future_velocity - base.future_velocity).abs().max() > 1e-3
    dropped = model(*cond, actions, tau, None)
    assert dropped.future_velocity is None
    # fewer keys change the attention kernel's blocking, not the exact result
    tol = float_tol(dropped.action_velocity, base.action_velocity, terms=model_terms(cfg))
    assert torch.allclose(dropped.action_velocity, base.action_velocity, atol=tol, rtol=0)
    return base


@torch.no_grad()
def test_perturbing_future_tokens_leaves_the_actions_unchanged(setup):
    assert_actions_blind_to_the_future(*setup)


@torch.no_grad()
def test_padded_text_positions_have_no_effect(setup):
    cfg, model, (text, mask, vision, state), actions, future, tau = setup
    assert not mask.all()
    base = model(text, mask, vision, state, actions, tau, future)
    junk = torch.where(mask[..., None], text, text + 100.0)
    out = model(junk, mask, vision, state, actions, tau, future)
    tol = float_tol(out.action_velocity, base.action_velocity, terms=model_terms(cfg))
    assert torch.allclose(out.action_velocity, base.action_velocity, atol=tol, rtol=0)


@pytest.fixture(scope="module")
def noise_layer_setup():
    """``model_setup``'s inputs on a randomized model with the noise stream's own layer."""
    cfg, _, cond, actions, future, tau = model_setup()
    cfg = tiny_config(noise_layers=1)
    return cfg, randomized_model(cfg), cond, actions, future, tau


@torch.no_grad()
def test_the_noise_layer_keeps_the_actions_blind_to_the_future_tokens(noise_layer_setup):
    cfg, model, cond, actions, future, tau = noise_layer_setup
    base = assert_actions_blind_to_the_future(cfg, model, cond, actions, future, tau)
    # the layer is in the path: the same weights without it give other velocities
    without = DeleModel(tiny_config())
    without.load_state_dict({k: v for k, v in model.state_dict().items() if not k.startswith("noise_layers.")})
    other = without.eval()(*cond, actions, tau, future)
    assert (other.action_velocity - base.action_velocity).abs().max() > 1e-3


@torch.no_grad()
def test_the_noise_layer_leaves_the_condition_cache_exact(noise_layer_setup):
    cfg, model, cond, actions, _, tau = noise_layer_setup
    cache = model.encode_condition(*cond)
    joint = model(*cond, actions, tau, None)
    terms = model_terms(cfg)
    for x, y in zip([t for kv in cache.kv for t in kv], flat_kv(joint), strict=True):
        assert torch.allclose(x, y, atol=float_tol(x, y, terms=terms), rtol=0)
    cached = model.action_velocity(cache, actions, tau)
    tol = float_tol(cached, joint.action_velocity, terms=terms)
    assert torch.allclose(cached, joint.action_velocity, atol=tol, rtol=0)
    schedule = model.step_schedule(4)
    assert len(schedule.noise_layer_mods) == 4 and all(len(m) == 1 for m in schedule.noise_layer_mods)
    for k in range(4):
        direct = model.action_velocity(cache, actions, torch.full((3,), k / 4))
        scheduled = model.scheduled_velocity(cache, actions, schedule, k)
        assert torch.allclose(scheduled, direct, atol=float_tol(scheduled, direct, terms=terms), rtol=0)


@torch.no_grad()
def test_an_untrained_model_with_the_noise_layer_outputs_zero_velocity():
    cfg, _, cond, actions, future, tau = model_setup()
    torch.manual_seed(0)
    model = DeleModel(tiny_config(noise_layers=1)).eval()
    out = model(*cond, actions, tau, future)
    assert torch.all(out.action_velocity == 0) and torch.all(out.future_velocity == 0)
    # and the layer itself starts as the identity (its gates are zero)
    x = torch.randn(3, 5, model.cfg.hidden)
    assert torch.equal(model.noise_layers[0](x, model.time(tau), None), x)


def test_the_noise_layer_adds_its_own_parameters():
    def count(cfg):
        with torch.device("meta"):
            return sum(p.numel() for p in DeleModel(cfg).parameters())

    for cfg in (tiny_config(), DeleConfig()):
        d, r = cfg.hidden, cfg.mlp_ratio
        ada, qkv, out = d * 4 * d + 4 * d, d * 3 * d + 3 * d, d * d + d
        mlp = d * r * d + r * d + r * d * d + d
        layer = ada + qkv + out + mlp + cfg.heads  # the modulation, attention, MLP, per-head temperature
        one, two = (dataclasses.replace(cfg, noise_layers=n) for n in (1, 2))
        assert count(one) == count(cfg) + layer and count(two) == count(cfg) + 2 * layer
