"""Tests of dele.model: the block mask's consequences on the joint pass (condition, actions, future, padding)."""

from __future__ import annotations

import pytest
import torch
from float_helpers import float_tol
from policy_helpers import flat_kv, model_setup, model_terms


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


@torch.no_grad()
def test_perturbing_future_tokens_leaves_the_actions_unchanged(setup):
    cfg, model, cond, actions, future, tau = setup
    base = model(*cond, actions, tau, future)
    out = model(*cond, actions, tau, future + 5.0 * torch.randn_like(future))
    assert torch.equal(out.action_velocity, base.action_velocity)  # masked keys, same kernels: bit for bit
    assert (out.future_velocity - base.future_velocity).abs().max() > 1e-3
    dropped = model(*cond, actions, tau, None)
    assert dropped.future_velocity is None
    # fewer keys change the attention kernel's blocking, not the exact result
    tol = float_tol(dropped.action_velocity, base.action_velocity, terms=model_terms(cfg))
    assert torch.allclose(dropped.action_velocity, base.action_velocity, atol=tol, rtol=0)


@torch.no_grad()
def test_padded_text_positions_have_no_effect(setup):
    cfg, model, (text, mask, vision, state), actions, future, tau = setup
    assert not mask.all()
    base = model(text, mask, vision, state, actions, tau, future)
    junk = torch.where(mask[..., None], text, text + 100.0)
    out = model(junk, mask, vision, state, actions, tau, future)
    tol = float_tol(out.action_velocity, base.action_velocity, terms=model_terms(cfg))
    assert torch.allclose(out.action_velocity, base.action_velocity, atol=tol, rtol=0)
