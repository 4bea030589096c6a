"""``DatasetWriter``: episodes in, the v3.0 files out (the package docstring describes them).

The writer fills the data parquet and the mp4s episode by episode and keeps
the episodes' rows, tasks and running statistics; at close ``meta.py`` writes
them into ``meta/``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import DatasetError
from .layout import (
    DATA_PATH,
    DEFAULT_CHUNK_SIZE,
    DEFAULT_DATA_FILE_SIZE_IN_MB,
    DEFAULT_VIDEO_FILE_SIZE_IN_MB,
    INDEX_FEATURES,
    VIDEO_PATH,
    DatasetLayoutError,
    Feature,
    arrow_type,
    default_features,
    leaf_path,
    to_arrow,
)
from .meta import write_episodes, write_info, write_stats, write_tasks
from .stats import RunningStats, spaced
from .video import LOSSLESS, VideoCodec, VideoFile


@dataclass
class EpisodeBuffer:
    """One episode for ``DatasetWriter.add_episode``.

    Attributes:
        task: the episode's instruction.
        frames: per non-video feature, (N, *shape) values of the N frames (the
            index features are filled in by the writer).
        videos: per video feature, (N, H, W, 3) uint8 RGB frames.
        meta: the episode row's extra columns (``DatasetWriter.episode_columns``).
    """

    task: str
    frames: Mapping[str, np.ndarray]
    videos: Mapping[str, np.ndarray] = field(default_factory=dict)
    meta: Mapping[str, Any] = field(default_factory=dict)


def _next_file(chunk: int, file: int, chunks_size: int) -> tuple[int, int]:
    return (chunk + 1, 0) if file == chunks_size - 1 else (chunk, file + 1)


class DatasetWriter:
    """Writes a dataset in the v3.0 layout, one episode at a time (see the module docstring).

    Args:
        root: the dataset folder; must not exist or be empty.
        features: the dataset's own features (the index features are added).
        fps: frames per second of the data and the videos.
        robot_type: ``info.json``'s ``robot_type``.
        episode_columns: extra columns of the episodes table, name -> dtype
            (``bool``, ``int64``, ``float64``, ``string``).
        padded_by: feature -> its boolean pad feature, for statistics over
            unpadded steps only (the pad's shape is a prefix of the feature's).
        extra_info: further ``info.json`` keys (this project's: under ``"dele"``).
        codec: the video codec.
        stat_frames, image_stat_frames: frames per episode sampled for the
            quantiles / the camera statistics.
        append: continue the dataset at ``root`` (closed, with these features, fps
            and robot type): its episodes are kept and the new ones go into new
            files (:mod:`.append`); ``extra_info`` replaces its ``info.json`` extras.

    Statistics are of the stored values (a float32 feature's after rounding).

    Raises:
        DatasetLayoutError: ``root`` holds files already (without ``append``).
        DatasetError: a bad feature declaration; with ``append``, no dataset at
            ``root`` or one that differs.
    """

    def __init__(
        self,
        root: str | Path,
        features: Mapping[str, Feature],
        fps: int,
        robot_type: str,
        episode_columns: Mapping[str, str] | None = None,
        padded_by: Mapping[str, str] | None = None,
        extra_info: Mapping[str, Any] | None = None,
        codec: VideoCodec = LOSSLESS,
        chunks_size: int = DEFAULT_CHUNK_SIZE,
        data_files_size_in_mb: float = DEFAULT_DATA_FILE_SIZE_IN_MB,
        video_files_size_in_mb: float = DEFAULT_VIDEO_FILE_SIZE_IN_MB,
        stat_frames: int = 300,
        image_stat_frames: int = 20,
        append: bool = False,
    ) -> None:
        self.root = Path(root)
        if not append and self.root.exists() and any(self.root.iterdir()):
            raise DatasetLayoutError(self.root, "not empty: a dataset is written into a new folder")
        clash = sorted(set(features) & set(INDEX_FEATURES))
        if clash:
            raise DatasetError(f"features {clash} are the index features the writer adds itself")
        if any("/" in k for k in features):
            raise DatasetError("feature names must not contain '/'")
        self.features: dict[str, Feature] = {**default_features(), **dict(features)}
        self.video_keys = tuple(k for k, f in self.features.items() if f.dtype == "video")
        self.data_keys = tuple(k for k, f in self.features.items() if f.dtype != "video")
        self.padded_by = dict(padded_by or {})
        for key, pad in self.padded_by.items():
            fk, fp = self.features.get(key), self.features.get(pad)
            if fk is None or fp is None or fp.dtype != "bool" or fk.shape[: len(fp.shape)] != fp.shape:
                raise DatasetError(
                    f"padded_by {key!r} -> {pad!r}: the pad must be a bool feature whose shape prefixes the feature's"
                )
        self.episode_columns = dict(episode_columns or {})
        for name, kind in self.episode_columns.items():
            if kind not in ("bool", "int64", "float64", "string"):
                raise DatasetError(f"episode column {name!r}: dtype {kind!r} is not bool, int64, float64 or string")
        self.fps = int(fps)
        self.robot_type = robot_type
        self.extra_info = dict(extra_info or {})
        self.codec = codec
        self.chunks_size = int(chunks_size)
        self.data_mb, self.video_mb = data_files_size_in_mb, video_files_size_in_mb
        self.stat_frames, self.image_stat_frames = int(stat_frames), int(image_stat_frames)
        self._schema = pa.schema([(k, arrow_type(self.features[k])) for k in self.data_keys])
        self._data_file = (0, 0)
        self._data_writer = None
        self._videos: dict[str, VideoFile | None] = {k: None for k in self.video_keys}
        self._video_file = {k: (0, 0) for k in self.video_keys}
        self._stats = {k: RunningStats() for k, f in self.features.items() if f.dtype != "string"}
        self._image_frames = {k: 0 for k in self.video_keys}
        self.tasks: dict[str, int] = {}
        self.episodes: list[dict[str, Any]] = []
        self.total_frames = 0
        self.closed = False
        if append:
            from .append import continue_dataset

            continue_dataset(self)
        self.root.mkdir(parents=True, exist_ok=True)

    def _next(self, file: tuple[int, int]) -> tuple[int, int]:
        return _next_file(*file, self.chunks_size)

    # -- episodes --

    def add_episode(self, episode: EpisodeBuffer) -> int:
        """Append an episode; returns its ``episode_index``.

        Raises:
            DatasetError: missing or extra features, or arrays of the wrong shape or length.
        """
        if self.closed:
            raise DatasetError("add_episode on a closed DatasetWriter")
        own = [k for k in self.data_keys if k not in INDEX_FEATURES]
        missing = sorted(set(own) - set(episode.frames)) + sorted(set(self.video_keys) - set(episode.videos))
        extra = sorted(set(episode.frames) - set(own)) + sorted(set(episode.videos) - set(self.video_keys))
        if missing or extra:
            raise DatasetError(f"episode features: missing {missing}, unknown {extra}")
        lengths = {k: len(v) for k, v in [*episode.frames.items(), *episode.videos.items()]}
        n = next(iter(lengths.values())) if lengths else 0
        if n == 0 or any(v != n for v in lengths.values()):
            raise DatasetError(f"episode arrays must have one common, positive length, got {lengths}")
        columns_missing = sorted(set(self.episode_columns) - set(episode.meta))
        if columns_missing:
            raise DatasetError(f"episode meta lacks the columns {columns_missing}")
        own_values: dict[str, np.ndarray] = {}
        for key in own:
            arr = np.asarray(episode.frames[key])
            want = (n, *self.features[key].shape)
            if arr.shape != want and not (self.features[key].is_scalar and arr.shape == (n,)):
                raise DatasetError(f"episode feature {key!r} has shape {arr.shape}, expected {want}")
            own_values[key] = arr
        for key in self.video_keys:
            arr = np.asarray(episode.videos[key])
            if arr.shape != (n, *self.features[key].shape) or arr.dtype != np.uint8:
                raise DatasetError(
                    f"episode video {key!r} is {arr.dtype} {arr.shape}, expected uint8 {(n, *self.features[key].shape)}"
                )
        if not isinstance(episode.task, str) or not episode.task:
            raise DatasetError(f"episode task must be a non-empty string, got {episode.task!r}")
        ep = len(self.episodes)
        task = self.tasks.setdefault(episode.task, len(self.tasks))
        start = self.total_frames
        values: dict[str, np.ndarray] = {
            "timestamp": np.arange(n, dtype=np.float32) / np.float32(self.fps),
            "frame_index": np.arange(n, dtype=np.int64),
            "episode_index": np.full(n, ep, np.int64),
            "index": np.arange(start, start + n, dtype=np.int64),
            "task_index": np.full(n, task, np.int64),
            **own_values,
        }
        # data parquet: one row group per episode
        table = pa.Table.from_arrays(
            [to_arrow(values[k], self.features[k]) for k in self.data_keys], schema=self._schema
        )
        if self._data_writer is None:
            path = self.root / DATA_PATH.format(chunk_index=self._data_file[0], file_index=self._data_file[1])
            path.parent.mkdir(parents=True, exist_ok=True)
            floats = [
                leaf_path(k, self.features[k])
                for k in self.data_keys
                if self.features[k].dtype in ("float32", "float64")
            ]
            self._data_writer = pq.ParquetWriter(
                str(path), self._schema, compression="zstd", use_byte_stream_split=floats, use_dictionary=False
            )
            self._data_path = path
        self._data_writer.write_table(table)
        row: dict[str, Any] = {
            "episode_index": ep,
            "tasks": [episode.task],
            "length": n,
            "data/chunk_index": self._data_file[0],
            "data/file_index": self._data_file[1],
            "dataset_from_index": start,
            "dataset_to_index": start + n,
        }
        if self._data_path.stat().st_size >= self.data_mb * 2**20:
            self._data_writer.close()
            self._data_writer = None
            self._data_file = _next_file(*self._data_file, self.chunks_size)
        # videos: appended to each camera's current file
        for key in self.video_keys:
            frames = np.asarray(episode.videos[key])
            if self._videos[key] is None:
                c, f = self._video_file[key]
                path = self.root / VIDEO_PATH.format(video_key=key, chunk_index=c, file_index=f)
                self._videos[key] = VideoFile(path, frames.shape[1:3], self.fps, self.codec)
            video = self._videos[key]
            before = video.frames
            video.write(frames)
            c, f = self._video_file[key]
            row.update(
                {
                    f"videos/{key}/chunk_index": c,
                    f"videos/{key}/file_index": f,
                    f"videos/{key}/from_timestamp": before / self.fps,
                    f"videos/{key}/to_timestamp": (before + n) / self.fps,
                }
            )
            if video.size() >= self.video_mb * 2**20:
                video.close()
                self._videos[key] = None
                self._video_file[key] = _next_file(c, f, self.chunks_size)
            self._add_image_stats(key, frames)
        row.update({"meta/episodes/chunk_index": 0, "meta/episodes/file_index": 0})
        row.update({name: episode.meta[name] for name in self.episode_columns})
        self.episodes.append(row)
        self._add_stats(values, n)
        self.total_frames += n
        return ep

    def _add_stats(self, values: Mapping[str, np.ndarray], n: int) -> None:
        pick = spaced(n, self.stat_frames)
        for key in self.data_keys:
            if key not in self._stats:
                continue
            stored = np.asarray(values[key]).astype(self.features[key].dtype, copy=False)  # as the parquet holds it
            arr = stored.astype(np.float64).reshape((n, *self.features[key].shape))
            if key in self.padded_by:
                valid = ~np.asarray(values[self.padded_by[key]], dtype=bool).reshape(
                    (n, *self.features[self.padded_by[key]].shape)
                )
                rest = arr.shape[valid.ndim :]
                self._stats[key].add(arr[valid].reshape((-1, *rest)), arr[pick][valid[pick]].reshape((-1, *rest)))
            else:
                self._stats[key].add(arr, arr[pick])

    def _add_image_stats(self, key: str, frames: np.ndarray) -> None:
        pick = spaced(len(frames), self.image_stat_frames)
        self._image_frames[key] += len(pick)
        px = frames[pick].reshape(-1, 3).astype(np.float64) / 255.0
        sample = frames[pick][:, ::4, ::4].reshape(-1, 3).astype(np.float64) / 255.0
        self._stats[key].add(px, sample)

    # -- closing --

    def checkpoint(self) -> None:
        """Make what is written so far a readable dataset on disk: close the open data and
        video files (the next episode opens new ones) and write ``meta/`` for the
        episodes so far. If the process dies later, the folder is this dataset, with
        unreferenced files after it that a continuation (``append``) overwrites.

        Raises:
            DatasetError: the writer is closed, or no episode was added.
        """
        if self.closed:
            raise DatasetError("checkpoint on a closed DatasetWriter")
        if not self.episodes:
            raise DatasetError(f"{self.root}: no episode to checkpoint")
        if self._data_writer is not None:
            self._data_writer.close()
            self._data_writer = None
            self._data_file = self._next(self._data_file)
        for key, video in self._videos.items():
            if video is not None:
                video.close()
                self._videos[key] = None
                self._video_file[key] = self._next(self._video_file[key])
        self._write_meta()

    def close(self) -> Path:
        """Finish the files and write ``meta/``; returns the dataset folder.

        Raises:
            DatasetError: no episode was added.
        """
        if self.closed:
            return self.root
        self._close_files()
        self.closed = True
        if not self.episodes:
            raise DatasetError(f"{self.root}: no episode was written")
        self._write_meta()
        return self.root

    def _close_files(self) -> None:
        if self._data_writer is not None:
            self._data_writer.close()
            self._data_writer = None
        for key, video in self._videos.items():
            if video is not None:
                video.close()
                self._videos[key] = None

    def abort(self) -> None:
        """Close the open files without writing ``meta/`` (the folder is then no dataset)."""
        self._close_files()
        self.closed = True

    def __enter__(self) -> DatasetWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    def _write_meta(self) -> None:
        write_tasks(self.root, self.tasks)
        write_episodes(self.root, self.episodes, self.video_keys, self.episode_columns)
        write_stats(self.root, {k: s.result() for k, s in self._stats.items()}, self._image_frames)
        write_info(
            self.root,
            self.features,
            codec=self.codec,
            fps=self.fps,
            robot_type=self.robot_type,
            total_episodes=len(self.episodes),
            total_frames=self.total_frames,
            total_tasks=len(self.tasks),
            chunks_size=self.chunks_size,
            data_files_size_in_mb=self.data_mb,
            video_files_size_in_mb=self.video_mb,
            extra_info=self.extra_info,
        )
