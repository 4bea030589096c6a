"""Tests of dele.lerobot_v3.meta: the meta/ files written from the writer's state."""

from __future__ import annotations

import json

import pyarrow.parquet as pq
from dele.lerobot_v3 import LOSSLESS, Feature, default_features
from dele.lerobot_v3.meta import write_episodes, write_info, write_stats, write_tasks


def test_tasks_in_task_index_order_with_the_pandas_index(tmp_path):
    write_tasks(tmp_path, {"open": 1, "close": 0})
    table = pq.read_table(tmp_path / "meta" / "tasks.parquet")
    assert table.column("task").to_pylist() == ["close", "open"]
    assert table.column("task_index").to_pylist() == [0, 1]
    assert json.loads(table.schema.metadata[b"pandas"])["index_columns"] == ["task"]


def test_episodes_columns_in_order_with_their_types(tmp_path):
    row = {
        "episode_index": 0,
        "tasks": ["open"],
        "length": 5,
        "data/chunk_index": 0,
        "data/file_index": 0,
        "dataset_from_index": 0,
        "dataset_to_index": 5,
        "videos/cam/chunk_index": 0,
        "videos/cam/file_index": 0,
        "videos/cam/from_timestamp": 0.0,
        "videos/cam/to_timestamp": 0.5,
        "meta/episodes/chunk_index": 0,
        "meta/episodes/file_index": 0,
        "success": True,
    }
    write_episodes(tmp_path, [row], ["cam"], {"success": "bool"})
    table = pq.read_table(tmp_path / "meta" / "episodes" / "chunk-000" / "file-000.parquet")
    assert table.column_names == list(row)
    assert str(table.schema.field("videos/cam/to_timestamp").type) == "double"
    assert str(table.schema.field("success").type) == "bool"
    assert table.to_pylist() == [row]


def test_camera_stats_per_channel_and_empty_stats_left_out(tmp_path):
    (tmp_path / "meta").mkdir()
    cam = {"mean": [0.1, 0.2, 0.3], "count": [99]}
    write_stats(tmp_path, {"cam": cam, "state": {"mean": [1.0], "count": [5]}, "none": None}, {"cam": 4})
    stats = json.loads((tmp_path / "meta" / "stats.json").read_text())
    assert stats == {"cam": {"mean": [[[0.1]], [[0.2]], [[0.3]]], "count": [4]}, "state": {"mean": [1.0], "count": [5]}}


def test_info_declares_videos_and_appends_extra_keys(tmp_path):
    (tmp_path / "meta").mkdir()
    features = {**default_features(), "cam": Feature("video", (8, 12, 3))}
    totals = {"total_episodes": 2, "total_frames": 9, "total_tasks": 1}
    sizes = {"chunks_size": 1000, "data_files_size_in_mb": 100, "video_files_size_in_mb": 200}
    write_info(tmp_path, features, codec=LOSSLESS, fps=30, robot_type="r", extra_info={"dele": {}}, **totals, **sizes)
    info = json.loads((tmp_path / "meta" / "info.json").read_text())
    assert list(info)[-1] == "dele" and info["splits"] == {"train": "0:2"} and info["video_path"] is not None
    video = info["features"]["cam"]["info"]
    assert (video["video.height"], video["video.width"], video["video.fps"]) == (8, 12, 30)
    write_info(tmp_path, default_features(), codec=LOSSLESS, fps=30, robot_type="r", extra_info={}, **totals, **sizes)
    assert json.loads((tmp_path / "meta" / "info.json").read_text())["video_path"] is None
