"""Tests of dele.collect.dagger: the learner-or-expert driver, its labels, and a DAgger collection."""

from __future__ import annotations

import numpy as np
import pytest
from collect_helpers import collect_recorded
from dele.collect.collection import collect
from dele.collect.config import CollectError
from dele.collect.dagger import Dagger, DaggerExpert
from dele.collect.perturb import Perturbation
from dele.lerobot_v3 import LeRobotV3Dataset
from dele.runner import DEFAULT_CHECKPOINT

from dele_wbc.actions import ActionChunk

FIXED = "test_policy_collect_dagger:FixedExpert"
H = 60


def _chunk(value: float) -> ActionChunk:
    a = np.zeros((H, 14))
    a[:, 0] = value
    return ActionChunk.from_array(a)


class FixedExpert:
    """A privileged policy that emits the same chunk and counts its calls."""

    name = "fixed"
    privileged = True

    def __init__(self) -> None:
        self.calls = 0

    def reset(self, seed: int) -> None:
        self.calls = 0

    def act(self, obs, info):
        self.calls += 1
        return _chunk(0.001).to_array()


class FakeLearner:
    """Stands in for the checkpoint's runner: returns ``out`` and records what it was given."""

    def __init__(self, out) -> None:
        self.out, self.infos = out, []

    def reset(self, seed: int) -> None:
        pass

    def act(self, obs, info=None):
        self.infos.append(info)
        return self.out


def _driver(beta: float, learner_out) -> DaggerExpert:
    policy = DaggerExpert(FIXED, checkpoint=str(DEFAULT_CHECKPOINT), expert_probability=beta)
    policy.learner = FakeLearner(learner_out)
    policy.reset(3)
    return policy


@pytest.mark.parametrize(
    "fields, field",
    [
        ({"checkpoint": ""}, "checkpoint"),
        ({"expert_probability": 1.5}, "expert_probability"),
        ({"expert_probability": -0.1}, "expert_probability"),
        ({"expert_probability": float("nan")}, "expert_probability"),
        ({"steps": 0}, "steps"),
        ({"steps": True}, "steps"),
    ],
)
def test_dagger_rejects_values_out_of_range(fields, field):
    with pytest.raises(CollectError, match=field):
        Dagger(**{"checkpoint": "ckpt", **fields})


def test_beta_one_runs_the_expert_and_never_asks_the_learner():
    policy = _driver(1.0, _chunk(0.002))
    chunks = [policy.act({}, {}) for _ in range(5)]
    assert all(np.array_equal(c.to_array(), _chunk(0.001).to_array()) for c in chunks)
    assert policy.last_clean is None and policy.driven == 0 and policy.learner.infos == []
    assert policy.privileged and policy.name == "fixed+dagger"


def test_beta_zero_runs_the_learner_on_the_observation_alone_and_keeps_the_expert_chunk():
    policy = _driver(0.0, _chunk(0.002))
    chunk = policy.act({}, {"door": "privileged"})
    assert np.array_equal(chunk.to_array(), _chunk(0.002).to_array())
    assert np.array_equal(policy.last_clean.to_array(), _chunk(0.001).to_array()), "the label is the expert's"
    assert policy.learner.infos == [None], "the learner never sees info"
    assert policy.expert.calls == 1 and policy.driven == 1


def test_a_learner_chunk_that_fails_validation_gives_way_to_the_expert():
    policy = _driver(0.0, np.full((H, 14), np.nan))
    chunk = policy.act({}, {})
    assert np.array_equal(chunk.to_array(), _chunk(0.001).to_array())
    assert policy.learner_faults == 1 and policy.driven == 0 and policy.last_clean is None


def test_the_driver_choice_is_seeded_per_trial():
    policy = _driver(0.5, _chunk(0.002))

    def drivers(seed):
        policy.reset(seed)
        return [policy.act({}, {}).to_array()[0, 0] == 0.002 for _ in range(40)]

    a, b, c = drivers(7), drivers(7), drivers(8)
    assert a == b and a != c
    assert 8 < sum(a) < 32, "about half the chunks are the learner's"
    assert policy.expert.calls == 40, "the expert plans every chunk, whoever drives"


@pytest.mark.slow
def test_a_dagger_collection_labels_the_learner_chunks_with_the_expert(tmp_path):
    root = tmp_path / "door"
    dagger = Dagger(str(DEFAULT_CHECKPOINT), expert_probability=0.0)
    _, [(meta, arrays)] = collect_recorded(root, start_seed=10400, max_chunks=3, dagger=dagger, image_size=96)
    assert meta["perturbed_chunks"] == 3, "every chunk the learner's, relabelled"
    starts, pad = arrays["chunk_starts"], arrays["action_is_pad"]
    # at a chunk start the label is the expert's chunk from that state, not the learner's executed one,
    # for the 15 steps the chunk ran; past them it is padded (neither the expert's holding tail nor the next plan)
    assert np.allclose(arrays["action"][starts][:, :15], arrays["expert_chunks"][:, :15], atol=1e-9)
    assert pad[starts].tolist() == [[False] * 15 + [True] * 45] * 3
    assert pad[starts + 5].tolist() == [[False] * 10 + [True] * 50] * 3
    ds = LeRobotV3Dataset(root)
    recorded = {"checkpoint": str(DEFAULT_CHECKPOINT), "expert_probability": 0.0, "steps": None}
    assert ds.info["dele"]["dagger"] == recorded


def test_dagger_and_a_perturbation_are_separate_collections(tmp_path):
    with pytest.raises(CollectError, match="give one"):
        collect("door", 1, tmp_path / "x", perturbation=Perturbation(), dagger=Dagger("ckpt"), progress=False)
