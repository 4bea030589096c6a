"""Tests of dele.collect.rehearse: the miss draws, the rehearsing expert, and a recovery collection."""

from __future__ import annotations

import numpy as np
import pytest
from collect_helpers import collect_recorded
from dele.collect.collection import collect
from dele.collect.config import CollectError
from dele.collect.perturb import Perturbation
from dele.collect.rehearse import DIRECTIONS, MissRehearsal, RehearsingExpert
from dele.lerobot_v3 import LeRobotV3Dataset

DOOR_EXPERT = "dele_wbc.experts:DoorExpert"


@pytest.mark.parametrize(
    "fields",
    [
        {"probability": 1.5},
        {"probability": -0.1},
        {"max_offset": 0.2},
        {"min_offset": 0.0},
        {"min_offset": 0.05, "max_offset": 0.04},
    ],
)
def test_rehearsal_rejects_values_out_of_range(fields):
    with pytest.raises(CollectError, match="MissRehearsal"):
        MissRehearsal(**fields)


def test_offsets_are_a_direction_times_a_length_in_range_or_zero():
    rng = np.random.default_rng(0)
    always = [np.array(MissRehearsal(1.0, 0.03, 0.06).offset(rng)) for _ in range(300)]
    lengths = np.linalg.norm(always, axis=1)
    assert lengths.min() >= 0.03 and lengths.max() <= 0.06
    units = {tuple(np.round(o / np.linalg.norm(o), 9)) for o in always}
    assert units == {tuple(d) for d in DIRECTIONS}, "shallow, high and low all drawn"
    never = MissRehearsal(0.0)
    assert all(never.offset(rng) == (0.0, 0.0, 0.0) for _ in range(20))


def test_the_expert_draws_its_miss_per_trial_seed():
    expert = RehearsingExpert(DOOR_EXPERT, probability=1.0)
    expert.reset(10600)
    first = expert.offset
    assert expert.expert.config.first_grasp_offset == first and any(first)
    expert.reset(10601)
    again = RehearsingExpert(DOOR_EXPERT, probability=1.0)
    again.reset(10600)
    assert again.offset == first and expert.offset != first
    assert expert.privileged and expert.name == "door_expert+miss"


class NoRehearsal:
    """An expert without ``first_grasp_offset``."""

    def __init__(self) -> None:
        self.config = object()


def test_an_expert_that_cannot_rehearse_is_refused():
    with pytest.raises(CollectError, match="cannot rehearse"):
        RehearsingExpert("test_policy_collect_rehearse:NoRehearsal")


@pytest.mark.slow
def test_a_rehearsal_collection_masks_the_missed_approach(tmp_path):
    root = tmp_path / "door"
    rehearsal = MissRehearsal(probability=1.0)
    _, [(meta, arrays)] = collect_recorded(root, start_seed=10600, max_chunks=6, rehearsal=rehearsal)
    assert meta["masked_chunks"] >= 1
    starts, pad = arrays["chunk_starts"], arrays["action_is_pad"]
    masked_starts = [s for s in starts if pad[s, 0]]
    assert len(masked_starts) == meta["masked_chunks"], "each masked chunk's first frame starts masked"
    assert not pad[0, :15].any(), "the reach before the shifted approach is a label"
    ds = LeRobotV3Dataset(root)
    assert ds.info["dele"]["rehearsal"] == {"probability": 1.0, "min_offset": 0.03, "max_offset": 0.06}
    assert ds.episodes[0].extra["masked_chunks"] == meta["masked_chunks"]


def test_perturbation_and_rehearsal_are_separate_collections(tmp_path):
    with pytest.raises(CollectError, match="give one"):
        collect("door", 1, tmp_path / "x", perturbation=Perturbation(), rehearsal=MissRehearsal(), progress=False)
