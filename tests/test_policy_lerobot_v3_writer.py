"""Tests of dele.lerobot_v3.writer: the files match v3.0 (info.json keys, parquet columns, paths), stats, rollover."""

from __future__ import annotations

import json

import numpy as np
import pyarrow.parquet as pq
import pytest
from dele.errors import DatasetError
from dele.lerobot_v3 import (
    CODEBASE_VERSION,
    DATA_PATH,
    EPISODES_PATH,
    INDEX_FEATURES,
    INFO_KEYS,
    STAT_KEYS,
    VIDEO_PATH,
    DatasetLayoutError,
    DatasetWriter,
    EpisodeBuffer,
    Feature,
    LeRobotV3Dataset,
)
from dele.lerobot_v3.video import stream_pix_fmt
from float_helpers import float_tol
from lerobot_helpers import CAMS, FEATURES, H, three_episodes


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    return three_episodes(tmp_path_factory.mktemp("v3") / "ds")


def test_info_json_has_the_v3_fields(written):
    _, ds = written
    info = json.loads((ds.root / "meta" / "info.json").read_text())
    assert set(INFO_KEYS) <= set(info)
    assert info["codebase_version"] == CODEBASE_VERSION == "v3.0"
    assert (info["fps"], info["robot_type"], info["chunks_size"]) == (30, "astribot_s1", 1000)
    assert (info["total_episodes"], info["total_frames"], info["total_tasks"]) == (3, 33, 2)
    assert (info["data_files_size_in_mb"], info["video_files_size_in_mb"]) == (100, 200)
    assert info["splits"] == {"train": "0:3"} and info["dele"]["delta_mode"] == "incremental"
    assert info["data_path"] == DATA_PATH == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
    assert info["video_path"] == VIDEO_PATH == "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
    for key in INDEX_FEATURES:
        want = "float32" if key == "timestamp" else "int64"
        assert info["features"][key] == {"dtype": want, "shape": [1], "names": None}
    for key, feature in info["features"].items():
        assert {"dtype", "shape", "names"} <= set(feature), key
    video = info["features"][CAMS[0]]
    assert video["dtype"] == "video" and video["shape"] == [16, 24, 3]
    assert video["names"] == ["height", "width", "channels"]
    assert video["info"]["video.codec"] == "h264" and video["info"]["video.pix_fmt"] == "gbrp"
    assert (video["info"]["video.height"], video["info"]["video.width"], video["info"]["video.fps"]) == (16, 24, 30)
    assert info["features"]["action"]["shape"] == [H, 14]
    for cam in CAMS:
        path = ds.root / VIDEO_PATH.format(video_key=cam, chunk_index=0, file_index=0)
        assert path.is_file()
        # what info.json says of the stream is what a decoder reads back from the file
        assert stream_pix_fmt(path) == info["features"][cam]["info"]["video.pix_fmt"]


def test_parquet_columns_and_types(written):
    _, ds = written
    data = pq.read_table(ds.root / DATA_PATH.format(chunk_index=0, file_index=0))
    assert data.column_names == [
        *INDEX_FEATURES,
        "observation.state",
        "observation.ee_pose",
        "action",
        "action_is_pad",
        "sim_time",
    ]
    types = {f.name: str(f.type) for f in data.schema}
    assert types["timestamp"] == "float" and all(types[k] == "int64" for k in INDEX_FEATURES[1:])
    assert types["action"] == "fixed_size_list<element: fixed_size_list<element: float>[14]>[6]"
    episodes = pq.read_table(ds.root / EPISODES_PATH.format(chunk_index=0, file_index=0))
    for column in (
        "episode_index",
        "tasks",
        "length",
        "data/chunk_index",
        "data/file_index",
        "dataset_from_index",
        "dataset_to_index",
        "meta/episodes/chunk_index",
        "meta/episodes/file_index",
        "success",
        "seed",
    ):
        assert column in episodes.column_names, column
    for cam in CAMS:
        for part in ("chunk_index", "file_index", "from_timestamp", "to_timestamp"):
            assert f"videos/{cam}/{part}" in episodes.column_names
    rows = episodes.to_pylist()
    assert rows[1][f"videos/{CAMS[0]}/from_timestamp"] == pytest.approx(13 / 30)
    assert rows[1][f"videos/{CAMS[0]}/to_timestamp"] == pytest.approx(22 / 30)
    assert rows[2]["tasks"] == ["close the door"]
    tasks = pq.read_table(ds.root / "meta" / "tasks.parquet")
    assert tasks.to_pydict() == {"task_index": [0, 1], "task": ["open the door", "close the door"]}
    pandas_meta = json.loads(tasks.schema.metadata[b"pandas"])
    assert pandas_meta["index_columns"] == ["task"], "pandas (lerobot's load_tasks) reads the task as the index"


def test_stats_json(written):
    episodes, ds = written
    stats = json.loads((ds.root / "meta" / "stats.json").read_text())
    for key in [*INDEX_FEATURES, *FEATURES]:
        assert set(stats[key]) == set(STAT_KEYS), key
    action = np.concatenate(
        [np.asarray(ep.frames["action"], np.float32).astype(np.float64)[~ep.frames["action_is_pad"]] for ep in episodes]
    )
    # the moments are float64 sums over the values stored (after float32 rounding), n terms each
    n = len(action)
    mean = np.asarray(stats["action"]["mean"])
    np.testing.assert_allclose(mean, action.mean(0), atol=float_tol(action, terms=n + 1), rtol=0)
    # the variance E[x^2] - mean^2 carries the rounding of E[x^2] (n + 1 terms) and of mean^2 (3)
    var = np.square(np.asarray(stats["action"]["std"]))
    np.testing.assert_allclose(var, action.var(0), atol=float_tol(np.square(action), terms=n + 5), rtol=0)
    # the quantiles are of the float32 samples, interpolated in float64 (a product and a sum)
    q50 = np.quantile(action.astype(np.float32).astype(np.float64), 0.5, axis=0)
    np.testing.assert_allclose(stats["action"]["q50"], q50, atol=float_tol(q50, terms=2), rtol=0)
    assert stats["action"]["count"] == [len(action)], "padded steps are left out of the action statistics"
    assert np.array(stats["observation.ee_pose"]["mean"]).shape == (2, 4, 4)
    image = np.array(stats[CAMS[0]]["mean"])
    assert image.shape == (3, 1, 1) and np.all((image > 0) & (image < 1)), "per channel, scaled to [0, 1]"
    assert ds.stats()["observation.state"]["max"].shape == (25,)


def test_files_roll_over_by_size_and_chunk(tmp_path):
    rng = np.random.default_rng(1)
    features = {"observation.images.head": Feature("video", (64, 64, 3)), "action": Feature("float32", (2, 14))}
    episodes = [
        EpisodeBuffer(
            "t",
            {"action": rng.normal(size=(n, 2, 14))},
            {"observation.images.head": rng.integers(0, 256, (n, 64, 64, 3), dtype=np.uint8)},
        )
        for n in (40, 41, 42)
    ]
    # sizes of one byte: every episode fills its file (noise frames: ffmpeg has flushed most of them by then)
    with DatasetWriter(
        tmp_path / "ds",
        features,
        30,
        "astribot_s1",
        data_files_size_in_mb=1e-6,
        video_files_size_in_mb=1e-6,
        chunks_size=2,
    ) as writer:
        for ep in episodes:
            writer.add_episode(ep)
    ds = LeRobotV3Dataset(tmp_path / "ds")
    cam = "observation.images.head"
    files = [(e.data_file, (e.videos[cam].chunk_index, e.videos[cam].file_index)) for e in ds.episodes]
    assert files == [((0, 0), (0, 0)), ((0, 1), (0, 1)), ((1, 0), (1, 0))], "one file each; file 2 opens chunk 1"
    assert all(e.videos[cam].from_timestamp == 0.0 for e in ds.episodes)
    for e, ep in enumerate(episodes):
        assert np.array_equal(ds.video(cam, e), ep.videos[cam])
        assert np.array_equal(ds.frames([e])["action"], np.asarray(ep.frames["action"], np.float32))
    assert (tmp_path / "ds" / "data" / "chunk-001" / "file-000.parquet").is_file()
    assert (tmp_path / "ds" / VIDEO_PATH.format(video_key=cam, chunk_index=1, file_index=0)).is_file()


def test_writer_refuses_bad_declarations_and_episodes(tmp_path, written):
    _, ds = written
    with pytest.raises(DatasetLayoutError, match="not empty"):
        DatasetWriter(ds.root, FEATURES, 30, "astribot_s1")
    with pytest.raises(DatasetError, match="index features"):
        DatasetWriter(tmp_path / "a", {"index": Feature("int64", (1,))}, 30, "astribot_s1")
    with pytest.raises(DatasetError, match="padded_by"):
        DatasetWriter(tmp_path / "b", FEATURES, 30, "astribot_s1", padded_by={"action": "observation.state"})
    writer = DatasetWriter(tmp_path / "c", FEATURES, 30, "astribot_s1")
    with pytest.raises(DatasetError, match="missing"):
        writer.add_episode(EpisodeBuffer("x", {"action": np.zeros((3, H, 14))}))
    writer.abort()
    with pytest.raises(DatasetError, match="no episode"):
        DatasetWriter(tmp_path / "d", FEATURES, 30, "astribot_s1").close()
