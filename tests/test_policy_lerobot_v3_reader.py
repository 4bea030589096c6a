"""Tests of dele.lerobot_v3.reader: a bit-exact round trip, failed episodes flagged and left out, named errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
from dele.lerobot_v3 import VIDEO_PATH, DatasetLayoutError, LeRobotV3Dataset
from float_helpers import float_tol
from lerobot_helpers import CAMS, episode, three_episodes, write


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    return three_episodes(tmp_path_factory.mktemp("v3") / "ds")


def test_round_trip_same_actions_frames_and_indices(written):
    episodes, ds = written
    assert len(ds) == 3 and ds.tasks == ("open the door", "close the door")
    start = 0
    for e, ep in enumerate(episodes):
        got = ds.episode(e)
        n = len(ep.frames["action"])
        for key, value in ep.frames.items():
            want = np.asarray(value).astype(got[key].dtype)
            assert np.array_equal(got[key], want.reshape(got[key].shape)), key
        for cam in CAMS:
            assert np.array_equal(got[cam], ep.videos[cam]), f"{cam} frames differ after the lossless codec"
        assert np.array_equal(got["frame_index"], np.arange(n))
        assert np.array_equal(got["index"], np.arange(start, start + n))
        assert np.all(got["episode_index"] == e)
        assert np.all(got["task_index"] == (1 if e == 2 else 0))
        seconds = np.arange(n) / 30  # float32 k / 30: one rounded division
        assert got["timestamp"].dtype == np.float32
        np.testing.assert_allclose(got["timestamp"], seconds, atol=float_tol(seconds, dtype=np.float32), rtol=0)
        info = ds.episodes[e]
        assert (info.dataset_from_index, info.dataset_to_index, info.length) == (start, start + n, n)
        start += n


def test_failed_episodes_are_kept_flagged_and_left_out_by_default(written):
    _, ds = written
    assert [e.success for e in ds.episodes] == [True, False, True]
    assert ds.episode_indices() == [0, 2] and ds.episode_indices(success_only=False) == [0, 1, 2]
    assert set(ds.frames()["episode_index"].tolist()) == {0, 2}
    assert len(ds.frames(success_only=False)["index"]) == 33


def test_errors_name_the_file_and_the_problem(tmp_path):
    with pytest.raises(DatasetLayoutError, match=r"meta/info.json: missing"):
        LeRobotV3Dataset(tmp_path)
    rng = np.random.default_rng(2)
    broken = write(tmp_path / "broken", [episode(5, rng, True)])
    info_path = broken.root / "meta" / "info.json"
    info = json.loads(info_path.read_text())
    info_path.write_text(json.dumps({**info, "codebase_version": "v2.1"}))
    with pytest.raises(DatasetLayoutError, match="codebase_version 'v2.1'"):
        LeRobotV3Dataset(broken.root)
    info_path.write_text(json.dumps(info))
    video = broken.root / VIDEO_PATH.format(video_key=CAMS[0], chunk_index=0, file_index=0)
    video.write_bytes(video.read_bytes()[:200])
    with pytest.raises(DatasetLayoutError, match="file-000.mp4"):
        LeRobotV3Dataset(broken.root).video(CAMS[0], 0)
    broken.root.joinpath("meta", "info.json").write_text(json.dumps({**info, "total_frames": 6}))
    with pytest.raises(DatasetLayoutError, match="total_frames 6"):
        LeRobotV3Dataset(broken.root)
    with pytest.raises(DatasetLayoutError, match="lacks the keys"):
        broken.root.joinpath("meta", "info.json").write_text(json.dumps({"codebase_version": "v3.0"}))
        LeRobotV3Dataset(broken.root)
