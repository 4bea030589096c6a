"""Tests of dele.runner: the DELE policy behind the evaluation's chunk interface, in every task."""

from __future__ import annotations

import numpy as np
import pytest
from dele.checkpoint import save_checkpoint
from dele.config import DeleConfig
from dele.data import compute_stats
from dele.errors import CheckpointError
from dele.runner import DeleChunkPolicy
from dele.synthetic import synthetic_cache
from policy_helpers import randomized_model

from dele_wbc.actions import ActionChunk
from dele_wbc.tasks import make_env, task_names


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    cfg = DeleConfig(hidden=32, heads=2, depth=2, mlp_ratio=2)  # real encoders, a tiny random model
    stats = compute_stats(synthetic_cache(cfg, episodes=2, frames=8), cfg)
    return save_checkpoint(tmp_path_factory.mktemp("runner") / "ck", randomized_model(cfg, std=0.2), stats)


def test_chunks_from_the_observation_alone_and_seeded(checkpoint):
    """Not privileged: info is never read; a chunk validates strictly; reset(seed) makes the
    sampler's noise, so the same seed gives the same chunk."""
    policy = DeleChunkPolicy(checkpoint)
    assert policy.privileged is False
    env = make_env("door", image_size=(96, 96))
    obs, _ = env.reset(seed=3)
    policy.reset(7)
    first = policy.act(obs, None)
    assert isinstance(first, ActionChunk) and first.horizon == 60
    assert set(np.unique(first.gripper)) <= {0, 1}
    policy.reset(7)
    again = policy.act(obs, {"door": "privileged state a learned policy must not need"})
    np.testing.assert_array_equal(first.to_array(), again.to_array())
    policy.reset(8)
    assert not np.array_equal(first.to_array(), policy.act(obs, None).to_array())
    # one chunk through the whole stack
    _, _, _, _, info = env.step(first)
    assert info["fault"] is None or "rejected" not in info["fault"]
    env.close()


def test_a_missing_checkpoint_names_the_folder(tmp_path):
    with pytest.raises(CheckpointError, match="nowhere"):
        DeleChunkPolicy(tmp_path / "nowhere")


@pytest.mark.slow
@pytest.mark.parametrize("task", task_names())
def test_the_committed_checkpoint_runs_a_closed_loop_trial_of_every_task(task):
    """The committed checkpoint loads and drives one trial of each task through the whole
    stack (capped for CI: 20 chunks of the door, 4 of the others; success is measured by the
    evaluation, not asserted here). Every chunk it emits passes strict validation."""
    from dele.runner import DEFAULT_CHECKPOINT

    from dele_wbc.eval import EnvSpec, Factory, evaluate

    assert (DEFAULT_CHECKPOINT / "config.json").is_file(), f"no committed checkpoint at {DEFAULT_CHECKPOINT}"
    assert (DEFAULT_CHECKPOINT / "model.safetensors").stat().st_size < 50e6
    chunks = 20 if task == "door" else 4
    result = evaluate(
        Factory("dele.runner:DeleChunkPolicy"),
        EnvSpec(task, n_exec=15),
        n_trials=1,
        start_seed=1000,
        max_chunks=chunks,
        progress=False,
    )
    assert result.n_trials == 1
    trial = result.trials[0]
    assert trial.error is None, trial.error
    assert trial.n_chunks == chunks or trial.end in ("success", "unsafe")
    assert trial.n_faults == 0, "a chunk failed strict validation"


def test_limit_to_bounds_keeps_chunks_inside_the_interface():
    from dele.runner import limit_to_bounds

    from dele_wbc.actions import ActionSpec

    chunk = np.zeros((60, 14))
    chunk[3, 0] = -0.066  # a label artefact the policy learned: past the 0.05 m bound
    chunk[4, 10] = 0.9
    chunk[5, 6] = 1.0
    chunk[6, 1] = np.nan
    out = limit_to_bounds(chunk, ActionSpec())
    assert out[3, 0] == -0.05 and out[4, 10] == 0.5 and out[5, 6] == 1.0
    assert np.isnan(out[6, 1])  # left for validation to reject
    ActionChunk.from_array(np.nan_to_num(out), ActionSpec())


@pytest.mark.parametrize("scale", [-0.1, float("nan"), float("inf"), True, "1"])
def test_a_bad_noise_scale_is_a_config_error(checkpoint, scale):
    from dele.errors import PolicyConfigError

    with pytest.raises(PolicyConfigError, match="noise_scale"):
        DeleChunkPolicy(checkpoint, noise_scale=scale)


def _observation(seed: int) -> dict:
    from dele.inference import VIEWS

    rng = np.random.default_rng(seed)
    return {
        "images": {v: rng.integers(0, 256, size=(96, 96, 3), dtype=np.uint8) for v in VIEWS},
        "q": rng.normal(size=23),
        "gripper": np.zeros(2),
        "instruction": "open the door",
    }


@pytest.mark.parametrize("guidance", ["identity", "vjp"])
def test_act_with_prefix_runs_the_prefix_during_the_delay_and_guides_the_rest(checkpoint, guidance):
    """The first d rows are the prefix's, exactly; the sampled chunk (before those rows are set)
    lies closer to the prefix there than the unguided one; an empty prefix gives ``act``'s chunk."""
    from dele_wbc.actions import ChunkPrefix

    policy = DeleChunkPolicy(checkpoint, rtc={"guidance": guidance})
    obs = _observation(0)
    policy.reset(4)
    plain = policy.act(obs, None).to_array()
    policy.reset(4)
    np.testing.assert_array_equal(policy.act_with_prefix(obs, None, ChunkPrefix.empty()).to_array(), plain)
    d = 4
    rows = plain[:30].copy()
    rows[:, :6] = np.clip(rows[:, :6] + 0.01, -0.05, 0.05)  # a neighbouring chunk's tail
    rows[:, 7:13] = np.clip(rows[:, 7:13] - 0.01, -0.05, 0.05)
    prefix = ChunkPrefix(rows, d)
    policy.reset(4)
    chunk = policy.act_with_prefix(obs, None, prefix)
    assert isinstance(chunk, ActionChunk)
    np.testing.assert_array_equal(chunk.to_array()[:d], rows[:d])
    # the sample itself, before the delay's rows are replaced
    policy.reset(4)
    sampled = policy.policy.predict(
        obs["images"], policy_state(obs), obs["instruction"], policy._generator, prefix=prefix, rtc=policy.rtc
    )
    assert np.linalg.norm(sampled[:d] - rows[:d]) < np.linalg.norm(plain[:d] - rows[:d])


def test_a_prefix_past_the_bounds_still_gives_a_chunk(checkpoint):
    """A prefix re-anchored at a lagging hand (a first row past the 0.05 m bound) gives a valid
    chunk whose delay rows are the prefix's limited to the bounds, not a refused one."""
    from dele_wbc.actions import ChunkPrefix

    policy = DeleChunkPolicy(checkpoint)
    rows = np.zeros((30, 14))
    rows[0, 0], rows[0, 8] = 0.06, -0.07
    policy.reset(1)
    chunk = policy.act_with_prefix(_observation(2), None, ChunkPrefix(rows, 3))
    assert isinstance(chunk, ActionChunk) and policy.faults == 0
    expected = rows[:3].copy()
    expected[0, 0], expected[0, 8] = 0.05, -0.05
    np.testing.assert_array_equal(chunk.to_array()[:3], expected)


def test_guidance_weight_zero_gives_act_s_chunk(checkpoint):
    """beta = 0 and no delay: act_with_prefix's chunk is act's (same seed), whatever the prefix."""
    from dele_wbc.actions import ChunkPrefix
    from dele_wbc.eval.protocol import PrefixChunkPolicy

    policy = DeleChunkPolicy(checkpoint, rtc={"beta": 0.0})
    assert isinstance(policy, PrefixChunkPolicy)
    obs = _observation(1)
    policy.reset(2)
    plain = policy.act(obs, None).to_array()
    policy.reset(2)
    rows = np.full((30, 14), 0.01)
    rows[:, [6, 13]] = 1.0
    np.testing.assert_array_equal(policy.act_with_prefix(obs, None, ChunkPrefix(rows, 0)).to_array(), plain)


def policy_state(obs: dict) -> np.ndarray:
    from dele.inference import observation_state

    return observation_state(obs)


def test_a_bad_rtc_setting_is_a_config_error(checkpoint):
    from dele.errors import PolicyConfigError

    with pytest.raises(PolicyConfigError, match="beta"):
        DeleChunkPolicy(checkpoint, rtc={"beta": -1})
