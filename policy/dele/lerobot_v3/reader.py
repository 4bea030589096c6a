"""``LeRobotV3Dataset``: the project's own loader of the v3.0 layout (pyarrow and ffmpeg)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import DatasetError
from .layout import (
    CODEBASE_VERSION,
    DATA_PATH,
    EPISODE_COLUMNS,
    INDEX_FEATURES,
    INFO_KEYS,
    INFO_PATH,
    STATS_PATH,
    TASKS_PATH,
    VIDEO_PATH,
    DatasetLayoutError,
    Feature,
    from_arrow,
    read_json,
    read_parquet,
)
from .video import decode_video


@dataclass(frozen=True)
class VideoSpan:
    """Where an episode's frames lie in a camera's mp4."""

    chunk_index: int
    file_index: int
    from_timestamp: float
    to_timestamp: float


@dataclass(frozen=True)
class EpisodeInfo:
    """One row of the episodes table.

    Attributes:
        episode_index, length: the episode and its number of frames.
        tasks: its instructions.
        dataset_from_index, dataset_to_index: its rows ``[from, to)`` in dataset order.
        data_file: (chunk, file) of its data parquet.
        videos: per camera, its ``VideoSpan``.
        extra: the other columns (``success``, ``seed``, ...).
    """

    episode_index: int
    length: int
    tasks: tuple[str, ...]
    dataset_from_index: int
    dataset_to_index: int
    data_file: tuple[int, int]
    videos: Mapping[str, VideoSpan]
    extra: Mapping[str, Any]

    @property
    def success(self) -> bool:
        """The episode succeeded (datasets without a ``success`` column: every episode)."""
        return bool(self.extra.get("success", True))


class LeRobotV3Dataset:
    """A dataset in the v3.0 layout, read with pyarrow and ffmpeg (the project's own loader).

    Args:
        root: the dataset folder.

    Raises:
        DatasetLayoutError: a file is missing or disagrees with the layout
            (the message names the file and the problem).
    """

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        info_path = self.root / INFO_PATH
        self.info: dict[str, Any] = read_json(info_path)
        missing = [k for k in INFO_KEYS if k not in self.info]
        if missing:
            raise DatasetLayoutError(info_path, f"lacks the keys {missing}")
        if self.info["codebase_version"] != CODEBASE_VERSION:
            raise DatasetLayoutError(
                info_path, f"codebase_version {self.info['codebase_version']!r}, this loader reads {CODEBASE_VERSION!r}"
            )
        try:
            self.features = {k: Feature.from_json(v) for k, v in self.info["features"].items()}
        except (KeyError, TypeError, DatasetError) as exc:
            raise DatasetLayoutError(info_path, f"a malformed feature ({exc})") from exc
        absent = [k for k in INDEX_FEATURES if k not in self.features]
        if absent:
            raise DatasetLayoutError(info_path, f"features lack the index features {absent}")
        self.fps = int(self.info["fps"])
        self.video_keys = tuple(k for k, f in self.features.items() if f.dtype == "video")
        tasks = read_parquet(self.root / TASKS_PATH)
        if not {"task_index", "task"} <= set(tasks.column_names):
            raise DatasetLayoutError(self.root / TASKS_PATH, f"columns {tasks.column_names}, expected task, task_index")
        order = np.argsort(tasks.column("task_index").to_numpy())
        names = tasks.column("task").to_pylist()
        self.tasks: tuple[str, ...] = tuple(names[i] for i in order)
        self.episodes: tuple[EpisodeInfo, ...] = tuple(self._read_episodes())
        total = sum(e.length for e in self.episodes)
        if len(self.episodes) != self.info["total_episodes"] or total != self.info["total_frames"]:
            raise DatasetLayoutError(
                info_path,
                f"total_episodes {self.info['total_episodes']}, total_frames "
                f"{self.info['total_frames']}; the episodes table has "
                f"{len(self.episodes)} episodes of {total} frames",
            )

    def _read_episodes(self) -> list[EpisodeInfo]:
        folder = self.root / "meta" / "episodes"
        paths = sorted(folder.glob("chunk-*/file-*.parquet"))
        if not paths:
            raise DatasetLayoutError(folder, "no episodes parquet (chunk-XXX/file-XXX.parquet)")
        needed = list(EPISODE_COLUMNS)
        for key in self.video_keys:
            needed += [f"videos/{key}/{c}" for c in ("chunk_index", "file_index", "from_timestamp", "to_timestamp")]
        out: list[EpisodeInfo] = []
        for path in paths:
            table = read_parquet(path)
            absent = [c for c in needed if c not in table.column_names]
            if absent:
                raise DatasetLayoutError(path, f"lacks the columns {absent}")
            rows = table.to_pylist()
            for row in rows:
                videos = {
                    k: VideoSpan(
                        int(row[f"videos/{k}/chunk_index"]),
                        int(row[f"videos/{k}/file_index"]),
                        float(row[f"videos/{k}/from_timestamp"]),
                        float(row[f"videos/{k}/to_timestamp"]),
                    )
                    for k in self.video_keys
                }
                extra = {
                    k: v for k, v in row.items() if k not in needed and not k.startswith(("videos/", "meta/", "stats/"))
                }
                out.append(
                    EpisodeInfo(
                        episode_index=int(row["episode_index"]),
                        length=int(row["length"]),
                        tasks=tuple(row["tasks"]),
                        dataset_from_index=int(row["dataset_from_index"]),
                        dataset_to_index=int(row["dataset_to_index"]),
                        data_file=(int(row["data/chunk_index"]), int(row["data/file_index"])),
                        videos=videos,
                        extra=extra,
                    )
                )
        out.sort(key=lambda e: e.episode_index)
        if [e.episode_index for e in out] != list(range(len(out))):
            raise DatasetLayoutError(folder, "episode_index is not 0 .. N-1")
        return out

    # -- selection --

    def __len__(self) -> int:
        return len(self.episodes)

    def episode_indices(self, success_only: bool = True) -> list[int]:
        """Indices of the episodes to use: the successful ones unless ``success_only`` is False."""
        return [e.episode_index for e in self.episodes if e.success or not success_only]

    def _select(self, episodes: Iterable[int] | None, success_only: bool) -> list[int]:
        if episodes is None:
            return self.episode_indices(success_only)
        chosen = [int(e) for e in episodes]
        bad = [e for e in chosen if not 0 <= e < len(self.episodes)]
        if bad:
            raise DatasetError(f"{self.root}: no episodes {bad} (it has {len(self.episodes)})")
        return chosen

    # -- frames --

    def frames(
        self, episodes: Iterable[int] | None = None, columns: Sequence[str] | None = None, success_only: bool = True
    ) -> dict[str, np.ndarray]:
        """Per-frame columns of ``episodes`` (default: the successful ones), rows in the given episode order.

        Returns:
            ``{feature: (N, *shape)}`` (scalars as ``(N,)``) for ``columns``
            (default: every non-video feature).

        Raises:
            DatasetLayoutError: a data file is missing, lacks a column, or disagrees with the episodes table.
        """
        chosen = self._select(episodes, success_only)
        keys = list(columns) if columns is not None else [k for k, f in self.features.items() if f.dtype != "video"]
        unknown = [k for k in keys if k not in self.features or self.features[k].dtype == "video"]
        if unknown:
            raise DatasetError(f"{self.root}: no frame features {unknown}")
        read = list(dict.fromkeys([*keys, "episode_index", "frame_index"]))
        by_file: dict[tuple[int, int], list[int]] = {}
        for e in chosen:
            by_file.setdefault(self.episodes[e].data_file, []).append(e)
        parts: dict[int, dict[str, np.ndarray]] = {}
        for (c, f), eps in by_file.items():
            path = self.root / DATA_PATH.format(chunk_index=c, file_index=f)
            table = read_parquet(path)
            absent = [k for k in read if k not in table.column_names]
            if absent:
                raise DatasetLayoutError(path, f"lacks the columns {absent}")
            cols = {k: from_arrow(table.column(k), self.features[k]) for k in read}
            for e in eps:
                rows = np.flatnonzero(cols["episode_index"] == e)
                info = self.episodes[e]
                if rows.size != info.length or not np.array_equal(cols["frame_index"][rows], np.arange(info.length)):
                    raise DatasetLayoutError(
                        path,
                        f"episode {e} has {rows.size} rows in frame order "
                        f"{rows.size == info.length}, the episodes table says {info.length}",
                    )
                parts[e] = {k: cols[k][rows] for k in keys}
        if not chosen:
            return {k: np.empty((0, *(() if self.features[k].is_scalar else self.features[k].shape))) for k in keys}
        return {k: np.concatenate([parts[e][k] for e in chosen]) for k in keys}

    def video(self, key: str, episode: int) -> np.ndarray:
        """An episode's frames of camera ``key``: (length, H, W, 3) uint8."""
        if key not in self.video_keys:
            raise DatasetError(f"{self.root}: no video feature {key!r} (has {list(self.video_keys)})")
        info = self.episodes[self._select([episode], False)[0]]
        span = info.videos[key]
        path = self.root / VIDEO_PATH.format(video_key=key, chunk_index=span.chunk_index, file_index=span.file_index)
        start = int(round(span.from_timestamp * self.fps))
        frames = int(round(span.to_timestamp * self.fps)) - start
        if frames != info.length:
            raise DatasetLayoutError(
                path, f"episode {episode}'s span holds {frames} frames, its length is {info.length}"
            )
        return decode_video(path, start, frames, self.features[key].shape, self.fps)

    def episode(self, episode: int, videos: bool = True) -> dict[str, np.ndarray]:
        """Every feature of one episode: its frame columns and (with ``videos``) its decoded frames."""
        out = self.frames([episode])
        if videos:
            for key in self.video_keys:
                out[key] = self.video(key, episode)
        return out

    def stats(self) -> dict[str, dict[str, np.ndarray]]:
        """``meta/stats.json`` as arrays."""
        data = read_json(self.root / STATS_PATH)
        return {k: {s: np.asarray(v) for s, v in d.items()} for k, d in data.items()}
