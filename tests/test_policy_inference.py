"""Tests of dele.inference: checkpoint + real encoders -> a strict-valid (H, 14) chunk; the instruction reaches it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from dele.checkpoint import load_checkpoint, save_checkpoint
from dele.config import DeleConfig
from dele.data import compute_stats
from dele.errors import EncoderError
from dele.flow import sample_actions
from dele.inference import VIEWS, DelePolicy, observation_state
from dele.synthetic import synthetic_cache
from float_helpers import float_tol
from policy_helpers import model_terms, randomized_model

from dele_wbc.actions import ActionChunk, ActionSpec
from dele_wbc.tasks.door.env import INSTRUCTION as DOOR
from dele_wbc.tasks.ice.env import INSTRUCTION as ICE
from dele_wbc.tasks.microwave.env import INSTRUCTION as MICROWAVE
from dele_wbc.tasks.pepsi.env import INSTRUCTION as PEPSI

TASK_INSTRUCTIONS = (DOOR, PEPSI, MICROWAVE, ICE)


def chunk_tol(policy: DelePolicy, *chunks: np.ndarray) -> float:
    """The float32 sampler's tolerance on decoded chunks: each Euler step one pass's rounding
    (``model_terms``) in normalised units, times the widest std (the decoding itself is float64)."""
    actions = policy.stats.actions
    normalised = [(c - actions.mean) / actions.scale for c in chunks]
    per_step = float_tol(*normalised, terms=model_terms(policy.config), dtype=np.float32)
    return policy.config.euler_steps * per_step * float(np.max(actions.scale))


@pytest.fixture(scope="module")
def policy(tmp_path_factory):
    cfg = DeleConfig(hidden=32, heads=2, depth=2, mlp_ratio=2)  # the real encoders' sizes, a tiny model
    stats = compute_stats(synthetic_cache(cfg, episodes=2, frames=8), cfg)
    path = save_checkpoint(tmp_path_factory.mktemp("inf") / "ck", randomized_model(cfg, std=0.2), stats)
    return DelePolicy.from_checkpoint(path)


def test_predict_from_raw_observation(policy):
    rng = np.random.default_rng(0)
    images = {v: rng.integers(0, 256, size=(96, 96, 3), dtype=np.uint8) for v in VIEWS}
    obs = {"q": rng.normal(size=23), "gripper": np.zeros(2), "images": images}
    state = observation_state(obs)
    assert state.shape == (25,)
    g = lambda: torch.Generator().manual_seed(0)  # noqa: E731
    chunk = policy.predict(images, state, "open the door", generator=g())
    assert chunk.shape == (60, 14) and chunk.dtype == np.float64
    assert set(np.unique(chunk[:, [6, 13]])) <= {0.0, 1.0}
    ActionChunk.from_array(chunk, ActionSpec(strict_gripper=True))
    assert "open the door" in policy.instruction_cache
    uncached = policy.predict(images, state, "open the door", generator=g(), cache=False)
    assert np.allclose(chunk, uncached, atol=chunk_tol(policy, chunk, uncached), rtol=0)
    with pytest.raises(EncoderError, match="views"):
        policy.predict({"head": images["head"]}, state, "open the door")


def test_noise_scale_sets_the_sampler_s_starting_noise(policy):
    rng = np.random.default_rng(1)
    images = {v: rng.integers(0, 256, size=(96, 96, 3), dtype=np.uint8) for v in VIEWS}
    state = observation_state({"q": rng.normal(size=23), "gripper": np.zeros(2)})
    g = lambda seed: torch.Generator().manual_seed(seed)  # noqa: E731
    try:
        # scale 1 is the flow's own sample: the noise sample_actions would draw itself
        policy.noise_scale = 1.0
        own = policy.predict(images, state, "open the door", generator=g(0))
        cfg = policy.config
        vision = policy.stats.vision.normalize(policy.vision(np.stack([images[v] for v in VIEWS])[None]))
        text, mask = policy.encode_instruction("open the door")
        q = policy.stats.state.normalize(torch.as_tensor(state, dtype=torch.float32)[None])
        from dele.normalize import decode_actions

        direct = sample_actions(policy.model, text, mask, vision, q, generator=g(0))
        want = decode_actions(direct[0], policy.stats.actions, cfg.gripper_dims, cfg.gripper_threshold, clamp=True)
        assert np.allclose(own, want, atol=chunk_tol(policy, own, want), rtol=0)
        # scale 0 starts every chunk from zero: the generator no longer matters
        policy.noise_scale = 0.0
        a = policy.predict(images, state, "open the door", generator=g(0))
        b = policy.predict(images, state, "open the door", generator=g(7))
        assert np.array_equal(a, b) and not np.allclose(a, own, atol=chunk_tol(policy, a, own), rtol=0)
    finally:
        policy.noise_scale = 1.0


def test_predict_clamps_to_the_data_range_as_the_config_says(policy, tmp_path):
    """``clamp_to_data_range`` of the checkpoint's config decides whether ``predict`` clips the
    continuous dimensions to the data's [min, max]: the same weights, once with it off."""
    cfg = dataclasses.replace(policy.config, clamp_to_data_range=False)
    path = save_checkpoint(tmp_path / "ck", randomized_model(cfg, std=0.2), policy.stats)  # the fixture's weights
    ckpt = load_checkpoint(path)
    assert policy.config.clamp_to_data_range and not ckpt.config.clamp_to_data_range
    free = DelePolicy(ckpt.build_model("cpu"), ckpt.stats, policy.vision, policy.text)
    rng = np.random.default_rng(2)
    images = {v: rng.integers(0, 256, size=(96, 96, 3), dtype=np.uint8) for v in VIEWS}
    state = observation_state({"q": rng.normal(size=23), "gripper": np.zeros(2)})
    try:
        policy.noise_scale = free.noise_scale = 30.0  # start far outside the data: the sample ends outside too
        clamped = policy.predict(images, state, "open the door", generator=torch.Generator().manual_seed(0))
        raw = free.predict(images, state, "open the door", generator=torch.Generator().manual_seed(0))
    finally:
        policy.noise_scale = 1.0
    actions, cont = policy.stats.actions, list(policy.config.continuous_dims)
    lo, hi = actions.min[cont], actions.max[cont]
    outside = (raw[:, cont] < lo) | (raw[:, cont] > hi)
    assert outside.any(), "clamp_to_data_range=False leaves the continuous dimensions unclipped"
    assert np.all((clamped[:, cont] >= lo) & (clamped[:, cont] <= hi)), "clamp_to_data_range=True clips them"
    np.testing.assert_allclose(clamped[:, cont], np.clip(raw[:, cont], lo, hi), atol=chunk_tol(policy, raw), rtol=0)
    bits = list(policy.config.gripper_dims)
    np.testing.assert_array_equal(clamped[:, bits], raw[:, bits])  # the gripper bits either way


def _views(seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {v: rng.integers(0, 256, size=(96, 96, 3), dtype=np.uint8) for v in VIEWS}


@torch.no_grad()
@pytest.mark.parametrize("text_tokens", [1, 12])
def test_the_instruction_reaches_the_model(policy, text_tokens):
    """The four tasks' instructions, encoded by the real frozen text encoder (pooled, the default,
    and per token), give four different text features, condition tokens and action velocities on the
    same views, state and noisy chunk: the model can tell the tasks apart by their instruction."""
    cfg = dataclasses.replace(policy.config, text_tokens=text_tokens)
    model = randomized_model(cfg, std=0.2)
    p = DelePolicy(model, policy.stats, policy.vision, policy.text)
    images = _views(3)
    vision = p.stats.vision.normalize(p.vision(np.stack([images[v] for v in VIEWS])[None]))
    state = observation_state({"q": np.zeros(23), "gripper": np.zeros(2)})
    q = p.stats.state.normalize(torch.as_tensor(state, dtype=torch.float32)[None])
    noisy = torch.randn(1, cfg.horizon, cfg.action_dim, generator=torch.Generator().manual_seed(0))
    tau = torch.full((1,), 0.5)
    texts, tokens, velocities = [], [], []
    for instruction in TASK_INSTRUCTIONS:
        text, mask = p.encode_instruction(instruction)
        assert text.shape == (1, text_tokens, 384)
        # pooled: one valid token; per token: [CLS] + word pieces + [SEP], the rest padding
        want = 1 if text_tokens == 1 else len(p.text.tokenizer(instruction)["input_ids"])
        assert int(mask.sum()) == want
        texts.append(text)
        tokens.append(model.embed_condition(text, mask, vision, q)[0])
        velocities.append(model.action_velocity(model.encode_condition(text, mask, vision, q), noisy, tau))
    for i in range(len(TASK_INSTRUCTIONS)):
        for j in range(i):
            assert (texts[i] - texts[j]).abs().max() > 1e-2, (TASK_INSTRUCTIONS[i], TASK_INSTRUCTIONS[j])
            assert (tokens[i] - tokens[j]).abs().max() > 1e-2
            assert (velocities[i] - velocities[j]).abs().max() > 1e-3
    # and through the sampler: the same observation and noise, another instruction, another chunk
    chunks = [sample_actions(model, *p.encode_instruction(s), vision, q, noise=noisy) for s in TASK_INSTRUCTIONS]
    tol = cfg.euler_steps * float_tol(*chunks, terms=model_terms(cfg))
    for i in range(1, len(chunks)):
        assert not torch.allclose(chunks[i], chunks[0], atol=tol, rtol=0)
