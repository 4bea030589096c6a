"""The ``meta/`` files a ``DatasetWriter`` writes at close (the package docstring describes them).

- ``meta/tasks.parquet``: ``task_index`` and ``task``, the task string being
  the pandas index, as lerobot writes it (the schema's ``pandas`` metadata
  names it, so ``pd.read_parquet`` restores it).
- ``meta/episodes/chunk-000/file-000.parquet``: one row per episode, the
  ``EPISODE_COLUMNS`` first, then each camera's four columns, the
  ``meta/episodes`` indices and the writer's extra columns; ``tasks`` is a list
  of strings, the rest int64 (the video timestamps float64, the extra columns
  their declared dtype).
- ``meta/stats.json``: each feature's statistics; a camera's are per channel,
  shape (3, 1, 1), its ``count`` the number of sampled frames.
- ``meta/info.json``: ``INFO_KEYS`` and the writer's ``extra_info``; a video
  feature's ``info`` holds its size, codec and fps.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from .layout import (
    CODEBASE_VERSION,
    DATA_PATH,
    EPISODE_COLUMNS,
    EPISODES_PATH,
    INFO_PATH,
    STATS_PATH,
    TASKS_PATH,
    VIDEO_PATH,
    Feature,
)
from .video import VideoCodec

__all__ = ["write_episodes", "write_info", "write_stats", "write_tasks"]


def _pandas_index_metadata(index: str, columns: Sequence[tuple[str, str]]) -> bytes:
    """The schema metadata pandas reads to restore ``index`` as the DataFrame's index."""
    kinds = {"int64": ("int64", "int64"), "string": ("unicode", "object")}
    return json.dumps(
        {
            "index_columns": [index],
            "column_indexes": [
                {
                    "name": None,
                    "field_name": None,
                    "pandas_type": "unicode",
                    "numpy_type": "object",
                    "metadata": {"encoding": "UTF-8"},
                }
            ],
            "columns": [
                {
                    "name": name,
                    "field_name": name,
                    "pandas_type": kinds[kind][0],
                    "numpy_type": kinds[kind][1],
                    "metadata": None,
                }
                for name, kind in columns
            ],
            "creator": {"library": "pyarrow", "version": pa.__version__},
            "pandas_version": "2.2.3",
        }
    ).encode()


def write_tasks(root: Path, tasks: Mapping[str, int]) -> None:
    """``meta/tasks.parquet`` of ``tasks`` (task -> task_index), in task_index order."""
    names = sorted(tasks, key=tasks.get)
    table = pa.table(
        {"task_index": pa.array([tasks[t] for t in names], pa.int64()), "task": pa.array(names, pa.string())}
    )
    table = table.replace_schema_metadata(
        {b"pandas": _pandas_index_metadata("task", [("task_index", "int64"), ("task", "string")])}
    )
    (root / "meta").mkdir(parents=True, exist_ok=True)
    pq.write_table(table, str(root / TASKS_PATH))


def write_episodes(
    root: Path,
    episodes: Sequence[Mapping[str, Any]],
    video_keys: Sequence[str],
    episode_columns: Mapping[str, str],
) -> None:
    """The episodes table of the writer's rows (``episode_columns``: extra column -> dtype)."""
    kinds = {
        "episode_index": "int64",
        "length": "int64",
        "data/chunk_index": "int64",
        "data/file_index": "int64",
        "dataset_from_index": "int64",
        "dataset_to_index": "int64",
        "meta/episodes/chunk_index": "int64",
        "meta/episodes/file_index": "int64",
    }
    for key in video_keys:
        kinds.update(
            {
                f"videos/{key}/chunk_index": "int64",
                f"videos/{key}/file_index": "int64",
                f"videos/{key}/from_timestamp": "float64",
                f"videos/{key}/to_timestamp": "float64",
            }
        )
    kinds.update(episode_columns)
    types = {"int64": pa.int64(), "float64": pa.float64(), "bool": pa.bool_(), "string": pa.string()}
    order = (
        list(EPISODE_COLUMNS)
        + [k for k in kinds if k.startswith("videos/")]
        + ["meta/episodes/chunk_index", "meta/episodes/file_index"]
        + list(episode_columns)
    )
    arrays = {}
    for name in order:
        col = [row[name] for row in episodes]
        arrays[name] = pa.array(col, pa.list_(pa.string()) if name == "tasks" else types[kinds[name]])
    path = root / EPISODES_PATH.format(chunk_index=0, file_index=0)
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.table(arrays), str(path))


def write_stats(root: Path, stats: Mapping[str, dict[str, Any] | None], image_frames: Mapping[str, int]) -> None:
    """``meta/stats.json`` of ``RunningStats.result()`` per feature (None: no values, left out).

    A camera's (a key of ``image_frames``, its number of sampled frames) is
    reshaped to LeRobot's (3, 1, 1) per statistic.
    """
    stats = dict(stats)
    for key, frames in image_frames.items():
        if stats.get(key) is not None:
            stats[key] = {k: ([frames] if k == "count" else [[[x]] for x in v]) for k, v in stats[key].items()}
    (root / STATS_PATH).write_text(json.dumps({k: v for k, v in stats.items() if v is not None}, indent=1))


def _video_feature(feature: Feature, codec: VideoCodec, fps: int) -> Feature:
    """A video feature with the ``info`` lerobot gives it (its own ``info`` keys win)."""
    h, w, _ = feature.shape
    return Feature(
        "video",
        feature.shape,
        ["height", "width", "channels"],
        {
            "video.height": h,
            "video.width": w,
            "video.codec": codec.codec,
            "video.pix_fmt": codec.pix_fmt,
            "video.is_depth_map": False,
            "video.fps": fps,
            "video.channels": 3,
            "has_audio": False,
            "video.encoder": codec.encoder,
            "video.lossless": codec.lossless,
            **dict(feature.info or {}),
        },
    )


def write_info(
    root: Path,
    features: Mapping[str, Feature],
    *,
    codec: VideoCodec,
    fps: int,
    robot_type: str,
    total_episodes: int,
    total_frames: int,
    total_tasks: int,
    chunks_size: int,
    data_files_size_in_mb: float,
    video_files_size_in_mb: float,
    extra_info: Mapping[str, Any],
) -> None:
    """``meta/info.json``: the ``INFO_KEYS``, then ``extra_info``'s keys."""
    has_video = False
    declared = {}
    for key, feature in features.items():
        if feature.dtype == "video":
            has_video = True
            feature = _video_feature(feature, codec, fps)
        declared[key] = feature.to_json()
    info = {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": robot_type,
        "total_episodes": total_episodes,
        "total_frames": total_frames,
        "total_tasks": total_tasks,
        "chunks_size": chunks_size,
        "data_files_size_in_mb": data_files_size_in_mb,
        "video_files_size_in_mb": video_files_size_in_mb,
        "fps": fps,
        "splits": {"train": f"0:{total_episodes}"},
        "data_path": DATA_PATH,
        "video_path": VIDEO_PATH if has_video else None,
        "features": declared,
    }
    info.update(extra_info)
    (root / INFO_PATH).write_text(json.dumps(info, indent=4))
