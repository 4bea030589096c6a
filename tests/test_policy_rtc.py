"""Tests of dele.rtc: the soft mask, the guidance weight and the guided Euler sampler."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from dele.errors import PolicyConfigError
from dele.flow import sample_actions
from dele.rtc import PrefixGuidance, RtcConfig, guidance_weight, prefix_guidance, soft_mask
from float_helpers import float_tol
from policy_helpers import condition_inputs, model_terms, randomized_model, tiny_config


def paper_mask(d: int, end: int, horizon: int) -> list[float]:
    """The paper's soft mask written out term by term (exponential schedule)."""
    out = []
    for i in range(horizon):
        if i < d:
            out.append(1.0)
        elif i < end:
            c = (end - i) / (end - d + 1)
            out.append(c * (math.exp(c) - 1.0) / (math.e - 1.0))
        else:
            out.append(0.0)
    return out


@pytest.mark.parametrize(("d", "end", "horizon"), [(3, 10, 16), (0, 8, 8), (5, 5, 12), (1, 60, 60), (4, 45, 60)])
def test_the_soft_mask_is_the_paper_s_formula(d, end, horizon):
    w = soft_mask(d, end, horizon)
    expected = paper_mask(d, end, horizon)
    # exp(c) - 1 written out loses up to a few ulps of exp(c) <= e to cancellation (expm1 does not)
    np.testing.assert_allclose(w, expected, rtol=0, atol=4 * math.e * np.finfo(np.float64).eps)
    assert np.all(np.diff(w) <= 0) and np.all(w[:d] == 1.0) and np.all(w[end:] == 0.0)


def test_the_other_schedules_and_a_soft_region_that_ends_before_the_delay():
    # the reference implementation's example: start 2, end 6, 10 steps, linear
    np.testing.assert_allclose(soft_mask(2, 6, 10, "linear"), [1, 1, 0.8, 0.6, 0.4, 0.2, 0, 0, 0, 0], atol=1e-15)
    np.testing.assert_array_equal(soft_mask(2, 6, 10, "ones"), [1] * 6 + [0] * 4)
    np.testing.assert_array_equal(soft_mask(2, 6, 10, "zeros"), [1, 1] + [0] * 8)
    np.testing.assert_array_equal(soft_mask(5, 3, 8), [1, 1, 1, 0, 0, 0, 0, 0])  # the ones stop at the end
    with pytest.raises(PolicyConfigError, match="schedule"):
        soft_mask(1, 4, 8, "cubic")


def test_the_guidance_weight_is_clipped_at_beta():
    assert guidance_weight(0.0, 5.0) == 5.0
    assert guidance_weight(0.3, 0.0) == 0.0
    tau = 0.6
    exact = (1 - tau) / tau * (tau**2 + (1 - tau) ** 2) / (1 - tau) ** 2
    assert exact < 5.0 and guidance_weight(tau, 5.0) == pytest.approx(exact, rel=4 * np.finfo(float).eps)
    assert guidance_weight(0.1, 5.0) == 5.0  # the formula gives 9.1 there
    assert guidance_weight(0.1, 20.0) == pytest.approx(0.9 / 0.1 * (0.01 + 0.81) / 0.81)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("beta", -1.0),
        ("beta", float("nan")),
        ("beta", True),
        ("schedule", "cubic"),
        ("guidance", "backprop"),
        ("execution_horizon", -1),
        ("execution_horizon", 2.5),
        ("execution_horizon", True),
    ],
)
def test_a_bad_rtc_field_is_a_config_error_naming_it(field, value):
    with pytest.raises(PolicyConfigError, match=field):
        RtcConfig(**{field: value})


def test_rtc_config_from_a_mapping():
    assert RtcConfig.from_dict({"beta": 2.0, "schedule": "linear"}) == RtcConfig(beta=2.0, schedule="linear")
    assert RtcConfig.from_dict(RtcConfig(guidance="vjp").to_dict()) == RtcConfig(guidance="vjp")
    with pytest.raises(PolicyConfigError, match="max_guidance"):
        RtcConfig.from_dict({"max_guidance": 5})


@pytest.fixture(scope="module")
def sampler():
    cfg = tiny_config()
    model = randomized_model(cfg)
    inputs = condition_inputs(cfg, batch=1)
    noise = torch.randn(1, cfg.horizon, cfg.action_dim, generator=torch.Generator().manual_seed(0))
    target = torch.randn(6, cfg.action_dim, generator=torch.Generator().manual_seed(1))
    return cfg, model, inputs, noise, target


@pytest.mark.parametrize("cache", [True, False])
@pytest.mark.parametrize("mode", ["identity", "vjp"])
def test_guidance_weight_zero_leaves_the_sampler_unchanged(sampler, cache, mode):
    cfg, model, inputs, noise, target = sampler
    plain = sample_actions(model, *inputs, noise=noise, cache=cache)
    guide = prefix_guidance(target, 3, cfg.horizon, RtcConfig(guidance=mode), like=noise)
    off = PrefixGuidance(guide.target, guide.weights, 0.0, vjp=guide.vjp)
    out = sample_actions(model, *inputs, noise=noise, cache=cache, guidance=off)
    if mode == "identity":
        torch.testing.assert_close(out, plain, rtol=0, atol=0)  # v + 0 * g is v
    else:  # the same passes, run with autograd recording
        tol = cfg.euler_steps * float_tol(out, plain, terms=model_terms(cfg, future=False))
        torch.testing.assert_close(out, plain, rtol=0, atol=tol)
    # beta = 0 in the config: no guidance at all
    assert prefix_guidance(target, 3, cfg.horizon, RtcConfig(beta=0.0), like=noise) is None


@pytest.mark.parametrize("mode", ["identity", "vjp"])
def test_guidance_pulls_the_first_steps_towards_the_prefix(sampler, mode):
    cfg, model, inputs, noise, target = sampler
    d = 3
    plain = sample_actions(model, *inputs, noise=noise)
    guide = prefix_guidance(target, d, cfg.horizon, RtcConfig(beta=5.0, guidance=mode), like=noise)  # the paper's
    guided = sample_actions(model, *inputs, noise=noise, guidance=guide)
    before = torch.linalg.norm(plain[0, :d] - target[:d])
    after = torch.linalg.norm(guided[0, :d] - target[:d])
    assert after < 0.7 * before, (before, after)
    # past the soft region (the prefix's 6 rows) the weights are 0, yet the steps follow the guided ones
    assert torch.all(guide.weights[0, 6:] == 0)


def test_the_prefix_is_padded_with_its_last_row_and_cut_to_the_horizon(sampler):
    cfg, _, _, noise, target = sampler
    guide = prefix_guidance(target, 2, cfg.horizon, RtcConfig(), like=noise)
    assert guide.target.shape == (1, cfg.horizon, cfg.action_dim)
    torch.testing.assert_close(guide.target[0, 6:], target[-1:].expand(cfg.horizon - 6, -1))
    long = torch.randn(cfg.horizon + 4, cfg.action_dim)
    assert prefix_guidance(long, 2, cfg.horizon, RtcConfig(), like=noise).target.shape[1] == cfg.horizon
    assert prefix_guidance(target[:0], 0, cfg.horizon, RtcConfig(), like=noise) is None
    # the execution horizon moves the soft region's end to H - s
    guide = prefix_guidance(target, 2, cfg.horizon, RtcConfig(execution_horizon=cfg.horizon - 4), like=noise)
    np.testing.assert_allclose(guide.weights[0, :, 0].numpy(), soft_mask(2, 4, cfg.horizon), rtol=1e-6)
