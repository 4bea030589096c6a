"""Tests of dele.collect.perturb: the drift, its clean targets, the perturbed expert, and a collection under it."""

from __future__ import annotations

import numpy as np
import pytest
from collect_helpers import collect_recorded
from dele.collect.config import CollectError
from dele.collect.perturb import Perturbation, PerturbedExpert, clean_targets, perturb_chunk
from dele.lerobot_v3 import LeRobotV3Dataset

from dele_wbc.actions import ActionChunk, ActionSpec, ChunkAnchor
from dele_wbc.controller import chassis_pose
from dele_wbc.errors import ActionError

H = 20


def _chunk(seed: int = 0, spec: ActionSpec | None = None) -> ActionChunk:
    rng = np.random.default_rng(seed)
    a = np.zeros((H, 14))
    for arm in (0, 7):
        a[:, arm : arm + 3] = rng.uniform(-0.01, 0.01, (H, 3))
        a[:, arm + 3 : arm + 6] = rng.uniform(-0.05, 0.05, (H, 3))
    a[:, 13] = 1
    return ActionChunk.from_array(a, spec)


def _obs(q_chassis=(0.3, -0.2, 0.7), ee_shift=0.0) -> dict:
    ee = np.stack([np.eye(4), np.eye(4)])
    ee[0, :3, 3] = [0.5, 0.3, 1.0 + ee_shift]
    ee[1, :3, 3] = [0.5, -0.3, 1.0]
    ee[1, :3, :3] = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]])
    q = np.zeros(23)
    q[:3] = q_chassis
    return {"ee_poses": ee, "q": q}


def _anchor(obs: dict) -> ChunkAnchor:
    return ChunkAnchor(ee_poses=obs["ee_poses"], base_pose=chassis_pose(obs["q"][:3]))


@pytest.mark.parametrize(
    "field, value",
    [("probability", 1.5), ("probability", -0.1), ("max_offset", 0.5), ("max_angle", float("nan")), ("steps", 0)],
)
def test_perturbation_rejects_values_out_of_range(field, value):
    with pytest.raises(CollectError, match=field):
        Perturbation(**{field: value})


def test_drift_is_within_its_bounds():
    p = Perturbation(max_offset=0.03, max_angle=0.1)
    rng = np.random.default_rng(1)
    drifts = np.stack([p.drift(rng) for _ in range(200)])
    assert np.linalg.norm(drifts[..., :3], axis=-1).max() <= 0.03
    assert np.abs(drifts[..., 3:]).max() <= 0.1
    assert np.linalg.norm(drifts[..., :3], axis=-1).max() > 0.02, "lengths spread over the range"


def test_perturbed_chunk_drifts_by_the_offset_over_its_steps_and_keeps_the_gripper():
    clean = _chunk()
    drift = np.zeros((2, 6))
    drift[0, :3] = [0.02, -0.01, 0.005]
    noisy = perturb_chunk(clean, drift, 5)
    anchor = _anchor(_obs())
    p_clean, p_noisy = clean.to_targets(anchor)[:, 0, :3, 3], noisy.to_targets(anchor)[:, 0, :3, 3]
    base_R = anchor.base_pose[:3, :3]
    assert np.allclose(p_noisy[4:] - p_clean[4:], base_R @ drift[0, :3]), "the whole offset after `steps` steps"
    assert np.allclose(p_noisy[1] - p_clean[1], base_R @ drift[0, :3] * 2 / 5)
    assert np.allclose(noisy.to_targets(anchor)[:, 1], clean.to_targets(anchor)[:, 1]), "no drift, no change"
    assert np.array_equal(noisy.gripper, clean.gripper)


def test_perturbed_chunk_refuses_other_delta_modes_and_bound_breaks():
    with pytest.raises(CollectError, match="incremental"):
        perturb_chunk(_chunk(spec=ActionSpec(delta_mode="chunk_relative")), np.zeros((2, 6)), 5)
    drift = np.zeros((2, 6))
    drift[1, 0] = 0.2
    with pytest.raises(ActionError):
        perturb_chunk(_chunk(), drift, 2)  # 10 cm a step, past the 5 cm bound


def test_clean_targets_recover_the_expert_targets_whatever_the_anchor_ee():
    clean = _chunk(3)
    drift = np.array([[0.02, 0.01, -0.01, 0.05, -0.08, 0.1], [-0.03, 0.0, 0.01, -0.1, 0.02, 0.0]])
    noisy = perturb_chunk(clean, drift, 15)
    obs = _obs()
    # the environment computes its targets from its own anchor: same chassis, EE a little elsewhere
    env_anchor = _anchor(_obs(ee_shift=0.004))
    executed = noisy.to_targets(env_anchor)[:15]
    got = clean_targets(executed, noisy, clean, obs)
    assert np.allclose(got, clean.to_targets(env_anchor)[:15], atol=1e-12)
    assert not np.allclose(executed, got, atol=1e-3)


class FixedExpert:
    """A privileged policy that always emits the same chunk (for the wrapper's tests)."""

    name = "fixed"
    privileged = True

    def __init__(self) -> None:
        self.resets: list[int] = []

    def reset(self, seed: int) -> None:
        self.resets.append(seed)

    def act(self, obs, info):
        return _chunk().to_array()


def test_perturbed_expert_off_passes_the_expert_chunk_through():
    policy = PerturbedExpert("test_policy_collect_perturb:FixedExpert", probability=0.0)
    policy.reset(4)
    chunk = policy.act({}, {})
    assert np.array_equal(chunk.to_array(), _chunk().to_array()) and policy.last_clean is None
    assert policy.expert.resets == [4] and policy.privileged and policy.name == "fixed+dart"


def test_perturbed_expert_keeps_the_clean_chunk_and_is_seeded():
    def run(seed):
        policy = PerturbedExpert("test_policy_collect_perturb:FixedExpert", probability=1.0, steps=15)
        policy.reset(seed)
        out = [policy.act({}, {}) for _ in range(3)]
        assert policy.perturbed == 3 and np.array_equal(policy.last_clean.to_array(), _chunk().to_array())
        return np.stack([c.to_array() for c in out])

    a, b, c = run(7), run(7), run(8)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert not np.allclose(a[0], _chunk().to_array()), "the returned chunk is the perturbed one"


@pytest.mark.slow
def test_a_perturbed_collection_labels_with_the_clean_expert_chunks(tmp_path):
    root = tmp_path / "door"
    _, [(meta, arrays)] = collect_recorded(root, max_chunks=3, perturbation=Perturbation(probability=1.0))
    assert meta["perturbed_chunks"] == 3
    starts = arrays["chunk_starts"]
    # at a chunk start the label is the expert's clean chunk, not the executed one
    assert np.allclose(arrays["action"][starts][:, :15], arrays["expert_chunks"][:, :15], atol=1e-9)
    ds = LeRobotV3Dataset(root)
    assert ds.info["dele"]["perturbation"] == {"probability": 1.0, "max_offset": 0.03, "max_angle": 0.1, "steps": 15}
    assert ds.episodes[0].extra["perturbed_chunks"] == 3
