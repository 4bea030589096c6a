"""Tests of dele.lerobot_v3.append: a dataset continued after closing equals one written at once."""

from __future__ import annotations

import json

import numpy as np
import pytest
from dele.errors import DatasetError
from dele.lerobot_v3 import DatasetWriter, Feature, LeRobotV3Dataset
from lerobot_helpers import CAMS, FEATURES, episode, write


def _episodes():
    rng = np.random.default_rng(3)
    return [episode(n, rng, success=s) for n, s in [(13, True), (9, False), (11, True), (7, True)]]


def _continue(root, episodes):
    return write(root, episodes, append=True)  # the helper's writer, continuing the dataset at root


def test_two_goes_give_the_dataset_of_one(tmp_path):
    eps = _episodes()
    once = write(tmp_path / "once", eps)
    write(tmp_path / "twice", eps[:2])
    twice = _continue(tmp_path / "twice", eps[2:])
    assert len(twice) == len(once) == 4 and twice.info["total_frames"] == once.info["total_frames"]
    a, b = once.frames(success_only=False), twice.frames(success_only=False)
    assert set(a) == set(b) and all(np.array_equal(a[k], b[k]) for k in a)
    for e in range(4):
        for cam in CAMS:
            assert np.array_equal(once.video(cam, e), twice.video(cam, e))
        assert once.episodes[e].extra == twice.episodes[e].extra
    # the first go's files stay; the second go's episodes are in new ones
    assert twice.episodes[1].data_file == (0, 0) and twice.episodes[2].data_file == (0, 1)
    stats_once = json.loads((once.root / "meta" / "stats.json").read_text())
    stats_twice = json.loads((twice.root / "meta" / "stats.json").read_text())
    assert stats_once.keys() == stats_twice.keys()
    for key in stats_once:
        for stat in stats_once[key]:
            # the same per-episode sums over the same stored values in the same order: bit for bit
            assert stats_twice[key][stat] == stats_once[key][stat], (key, stat)


def test_appending_to_another_layout_or_to_nothing_is_refused(tmp_path):
    eps = _episodes()
    write(tmp_path / "ds", eps[:1])
    other = {**FEATURES, "sim_time": Feature("float64", (2,))}
    with pytest.raises(DatasetError, match=r"cannot append: the dataset's features \['sim_time'\]"):
        DatasetWriter(tmp_path / "ds", other, 30, "astribot_s1", append=True)
    with pytest.raises(DatasetError, match="fps 30"):
        DatasetWriter(tmp_path / "ds", FEATURES, 15, "astribot_s1", append=True)
    with pytest.raises(DatasetError):
        DatasetWriter(tmp_path / "nothing", FEATURES, 30, "astribot_s1", append=True)


def test_a_writer_that_dies_after_a_checkpoint_leaves_that_dataset(tmp_path):
    eps = _episodes()
    root = tmp_path / "ds"
    writer = DatasetWriter(
        root,
        FEATURES,
        30,
        "astribot_s1",
        episode_columns={"success": "bool", "seed": "int64"},
        padded_by={"action": "action_is_pad"},
        extra_info={"dele": {"delta_mode": "incremental"}},
    )
    writer.add_episode(eps[0])
    writer.add_episode(eps[1])
    writer.checkpoint()
    writer.add_episode(eps[2])  # half-written files after the checkpoint ...
    writer.abort()  # ... and no meta/ for them: the process died
    died = LeRobotV3Dataset(root)
    assert len(died) == 2 and died.episodes[1].data_file == (0, 0)
    assert np.array_equal(died.video(CAMS[0], 1), eps[1].videos[CAMS[0]])
    continued = _continue(root, eps[2:])  # overwrites the unreferenced files
    once = write(tmp_path / "once", eps)
    a, b = once.frames(success_only=False), continued.frames(success_only=False)
    assert all(np.array_equal(a[k], b[k]) for k in a)
    for e in range(4):
        assert np.array_equal(once.video(CAMS[1], e), continued.video(CAMS[1], e))
    assert json.loads((once.root / "meta" / "stats.json").read_text()) == json.loads(
        (continued.root / "meta" / "stats.json").read_text()
    )
    with pytest.raises(DatasetError, match="closed"):
        writer.checkpoint()
