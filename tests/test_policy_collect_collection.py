"""Tests of dele.collect.collection: a collected two-episode door dataset loads back; labels, padding, flags,
seeds.

The episodes are short (two chunks of the expert, 32 px views): the trials end at
``max_chunks`` and count as failed, which is what a failed episode looks like.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from collect_helpers import collect_recorded
from dele.collect.collection import collect
from dele.collect.config import EVAL_SEEDS, CollectError
from dele.collect.frames import frame_features
from dele.labels import base_poses, label_targets
from dele.lerobot_v3 import LeRobotV3Dataset
from float_helpers import float_tol

from dele_wbc.actions import ActionSpec

pytestmark = pytest.mark.slow  # every test collects door episodes

N_EXEC = 15
CHUNKS = 2


@pytest.fixture(scope="module")
def collected(tmp_path_factory):
    root = tmp_path_factory.mktemp("collect") / "door"
    result, recorded = collect_recorded(root, 2, max_chunks=CHUNKS)
    return result, recorded, LeRobotV3Dataset(root)


def test_dataset_loads_back_with_the_same_actions_frames_and_indices(collected):
    result, recorded, ds = collected
    assert result.episodes == 2 and len(ds) == 2 and result.frames == 2 * CHUNKS * N_EXEC
    start = 0
    for e, (meta, arrays) in enumerate(recorded):
        got = ds.episode(e)
        n = meta["length"]
        assert n == CHUNKS * N_EXEC, "one frame per executed action step, no duplicate at chunk joins"
        assert np.array_equal(got["action_chunk"], arrays["action"].astype(np.float32))
        assert np.array_equal(got["action_chunk_is_pad"], arrays["action_is_pad"])
        # the per-frame action is the label's first step: from E_t to the step's own target T_t
        assert np.array_equal(got["action"], arrays["action"][:, 0].astype(np.float32))
        base = base_poses(arrays["q"])
        for t in range(n):
            first = label_targets(arrays["action"][t, :1], arrays["ee_poses"][t], base[t])[0]
            np.testing.assert_allclose(first, arrays["targets"][t], atol=1e-9, rtol=0)
        assert np.array_equal(got["observation.ee_pose"], arrays["ee_poses"])
        assert np.array_equal(got["command.ee_pose"], arrays["targets"])
        assert np.array_equal(got["command.gripper"], arrays["gripper_command"])
        assert np.array_equal(
            got["observation.state"], np.concatenate([arrays["q"], arrays["gripper"]], 1).astype(np.float32)
        )
        for cam in ("head", "left_wrist", "right_wrist"):
            assert np.array_equal(got[f"observation.images.{cam}"], arrays[f"images_{cam}"]), cam
        assert np.array_equal(got["frame_index"], np.arange(n))
        assert np.array_equal(got["index"], np.arange(start, start + n))
        assert np.all(got["episode_index"] == e) and np.all(got["task_index"] == 0)
        assert ds.episodes[e].extra["seed"] == 10000 + e
        assert ds.episodes[e].extra["label_violations"] == arrays["label_violations"].sum()
        start += n
    assert ds.tasks == ("open the door",)


def test_label_round_trip_reproduces_the_next_commanded_targets(collected):
    _, recorded, ds = collected
    meta, a = recorded[0]
    base = base_poses(a["q"])
    stored = ds.episode(0, videos=False)
    for t in range(meta["length"]):
        valid = ~a["action_is_pad"][t]
        want = a["targets"][t : t + valid.sum()]
        back = label_targets(a["action"][t], a["ee_poses"][t], base[t])
        np.testing.assert_allclose(back[valid], want, atol=1e-9, rtol=0)  # before float32 storage
        back32 = label_targets(stored["action_chunk"][t], stored["observation.ee_pose"][t], base[t])
        # what the dataset holds: each of up to H composed pose deltas rounded once to float32
        deltas = stored["action_chunk"][t].reshape(-1, 2, 7)[..., :6]
        tol = float_tol(deltas, terms=len(valid), dtype=np.float32)
        np.testing.assert_allclose(back32[valid], want, atol=tol, rtol=0)


def test_label_at_a_chunk_start_is_the_experts_chunk(collected):
    _, recorded, _ = collected
    _, a = recorded[1]
    for start, chunk in zip(a["chunk_starts"], a["expert_chunks"], strict=True):
        np.testing.assert_allclose(a["action"][start, :N_EXEC], chunk[:N_EXEC], atol=1e-9, rtol=0)


def test_a_chunk_past_the_episode_end_is_masked(collected):
    _, _, ds = collected
    frames = ds.episode(0, videos=False)
    n = ds.episodes[0].length
    pad = frames["action_chunk_is_pad"]
    assert pad.shape == (n, 60)
    assert np.array_equal(pad.sum(1), np.maximum(np.arange(n) + 60 - n, 0)), "steps t + j > N - 1 are flagged"
    last = frames["action_chunk"][n - 1]
    pose = [c for c in range(14) if c % 7 != 6]
    assert np.all(last[1:, pose] == 0.0), "padding holds the last target: zero incremental deltas"
    assert np.all(last[1:, [6, 13]] == frames["command.gripper"][n - 1]), "and the last gripper bits"


def test_failed_episodes_are_kept_flagged_and_left_out_by_default(collected):
    _, _, ds = collected
    assert [e.success for e in ds.episodes] == [False, False]
    assert [e.extra["end"] for e in ds.episodes] == ["max_chunks", "max_chunks"]
    assert all(np.isnan(e.extra["completion_time"]) for e in ds.episodes)
    assert ds.episode_indices() == [] and ds.episode_indices(success_only=False) == [0, 1]
    assert len(ds.frames()["index"]) == 0 and len(ds.frames(success_only=False)["index"]) == 60


def test_info_records_the_layout_and_the_label_convention(collected):
    _, _, ds = collected
    info = json.loads((ds.root / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == 30 and info["robot_type"] == "astribot_s1"
    assert info["dele"]["delta_mode"] == ActionSpec().delta_mode.value == "incremental"
    assert info["dele"]["horizon"] == 60 and info["dele"]["n_exec"] == N_EXEC
    assert set(info["features"]) >= set(frame_features(32)) | {
        "timestamp",
        "frame_index",
        "episode_index",
        "index",
        "task_index",
    }
    assert info["features"]["observation.state"]["shape"] == [25]
    assert info["features"]["observation.state"]["names"][-2:] == ["left_gripper_closure", "right_gripper_closure"]
    assert info["features"]["action"]["shape"] == [14]
    assert info["features"]["action_chunk"]["shape"] == [60, 14]
    assert info["features"]["observation.images.head"]["shape"] == [32, 32, 3]
    assert not any(p.name.startswith(".door-collect-") for p in ds.root.parent.iterdir()), "scratch removed"


def test_refuses_evaluation_seeds_and_a_used_folder(tmp_path, collected):
    assert {0, 19, 100, 119, 1000, 1019} <= EVAL_SEEDS
    with pytest.raises(CollectError, match="evaluation's seeds"):
        collect("door", 3, tmp_path / "x", start_seed=998, progress=False)
    with pytest.raises(CollectError, match="not empty"):
        collect("door", 1, collected[2].root, progress=False)
    with pytest.raises(CollectError, match="unknown task"):
        collect("window", 1, tmp_path / "y", progress=False)


def test_an_interrupted_collection_keeps_the_merged_episodes(tmp_path):
    def stop_at_the_second(meta, arrays):
        if meta["episode_ix"] == 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        collect(
            "door", 2, tmp_path / "door", max_chunks=1, image_size=16, progress=False, on_episode=stop_at_the_second
        )
    ds = LeRobotV3Dataset(tmp_path / "door")
    assert len(ds) == 1 and ds.episodes[0].length == N_EXEC
    assert "KeyboardInterrupt" in ds.info["dele"]["interrupted"]
    assert [p.name for p in tmp_path.iterdir()] == ["door"], "the scratch folder is gone"


@pytest.mark.parametrize("task", ["pepsi", "microwave"])
def test_every_registered_task_collects(tmp_path, task):
    from dele.collect.config import TASKS

    from dele_wbc.tasks import expert_path, make_env, task_names

    assert set(TASKS) == set(task_names()) and TASKS[task]["expert"] == expert_path(task)
    out = tmp_path / task
    result = collect(task, 1, out, workers=1, image_size=16, max_chunks=CHUNKS, progress=False)
    ds = LeRobotV3Dataset(out)
    assert result.episodes == 1 and len(ds) == 1 and ds.episodes[0].length == CHUNKS * N_EXEC
    assert ds.info["dele"]["task"] == task and ds.info["dele"]["expert"] == expert_path(task)
    env = make_env(task, image_size=None)
    try:
        assert ds.tasks == (env.unwrapped.task.instruction,)
    finally:
        env.close()
    frames = ds.episode(0, videos=False)
    assert frames["action"].shape == (CHUNKS * N_EXEC, 14) and frames["action_chunk"].shape == (CHUNKS * N_EXEC, 60, 14)


def test_a_stopped_collection_resumes_where_it_stopped(tmp_path):
    calls = {"n": 0}

    def stop_at_the_second(meta, arrays):
        calls["n"] += 1
        if calls["n"] == 2:
            # checkpointed after every episode: the first is a dataset on disk, marked unfinished
            on_disk = LeRobotV3Dataset(out)
            assert len(on_disk) == 1 and on_disk.info["dele"]["interrupted"].startswith("still running")
            raise KeyboardInterrupt

    out = tmp_path / "door"
    with pytest.raises(KeyboardInterrupt):
        collect(
            "door",
            3,
            out,
            workers=1,
            image_size=16,
            max_chunks=1,
            progress=False,
            on_episode=stop_at_the_second,
            checkpoint_every=1,
        )
    stopped = LeRobotV3Dataset(out)
    assert len(stopped) == 1 and "interrupted" in stopped.info["dele"]
    with pytest.raises(CollectError, match="not empty"):
        collect("door", 3, out, workers=1, image_size=16, max_chunks=1, progress=False)
    with pytest.raises(CollectError, match=r"collected with other \['image_size'\]"):
        collect("door", 3, out, workers=1, image_size=24, max_chunks=1, progress=False, resume=True)
    result = collect("door", 3, out, workers=2, image_size=16, max_chunks=1, progress=False, resume=True)
    resumed = LeRobotV3Dataset(out)
    assert result.episodes == 3 and [e.extra["seed"] for e in resumed.episodes] == [10000, 10001, 10002]
    assert "interrupted" not in resumed.info["dele"] and resumed.info["dele"]["resumed"] == [10001]
    whole = tmp_path / "whole"
    collect("door", 3, whole, workers=1, image_size=16, max_chunks=1, progress=False)
    once = LeRobotV3Dataset(whole)
    a, b = once.frames(success_only=False), resumed.frames(success_only=False)
    assert all(np.array_equal(a[k], b[k]) for k in a), "the same dataset as one collected at once"
    assert json.loads((whole / "meta" / "stats.json").read_text()) == json.loads(
        (out / "meta" / "stats.json").read_text()
    )
    with pytest.raises(CollectError, match="nothing to resume"):
        collect("door", 3, out, workers=1, image_size=16, max_chunks=1, progress=False, resume=True)
