"""The v3.0 layout's names, paths and feature declarations, and features as Arrow columns.

A feature of shape ``(1,)`` is a plain column; shape ``(d,)`` a fixed-size
list; ``(d1, d2, ...)`` nested fixed-size lists, outermost axis first (what
``datasets.Array2D`` reads). Every failure to read a file is a
``DatasetLayoutError`` naming the file and the problem.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import DatasetError, FileProblem

CODEBASE_VERSION = "v3.0"
"""The layout version this module writes and reads."""
DEFAULT_CHUNK_SIZE = 1000
"""Files per chunk folder."""
DEFAULT_DATA_FILE_SIZE_IN_MB = 100
DEFAULT_VIDEO_FILE_SIZE_IN_MB = 200

INFO_PATH = "meta/info.json"
STATS_PATH = "meta/stats.json"
TASKS_PATH = "meta/tasks.parquet"
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"

EPISODE_COLUMNS = (
    "episode_index",
    "tasks",
    "length",
    "data/chunk_index",
    "data/file_index",
    "dataset_from_index",
    "dataset_to_index",
)
"""The columns every row of ``meta/episodes`` holds first (then each video's and the stats')."""

INFO_KEYS = (
    "codebase_version",
    "robot_type",
    "total_episodes",
    "total_frames",
    "total_tasks",
    "chunks_size",
    "data_files_size_in_mb",
    "video_files_size_in_mb",
    "fps",
    "splits",
    "data_path",
    "video_path",
    "features",
)
"""The keys of ``meta/info.json`` (lerobot 0.6's ``create_empty_dataset_info``, audio left out)."""
STAT_KEYS = ("min", "max", "mean", "std", "count", "q01", "q10", "q50", "q90", "q99")
"""The statistics of each feature in ``meta/stats.json``."""
INDEX_FEATURES = ("timestamp", "frame_index", "episode_index", "index", "task_index")
"""Columns every frame carries, in this order, before the dataset's own."""
DTYPES = ("float32", "float64", "int64", "bool", "string", "video")
"""Feature dtypes this module knows."""


class DatasetLayoutError(FileProblem, DatasetError):
    """A dataset file is missing, malformed, or disagrees with the v3.0 layout (``path``, ``problem``)."""


@dataclass(frozen=True)
class Feature:
    """One entry of ``info.json``'s ``features``.

    Attributes:
        dtype: one of ``DTYPES``.
        shape: per-frame shape; ``(1,)`` for a scalar; ``(H, W, 3)`` for a video.
        names: labels: of each element for a vector, of the last axis for a
            matrix (``action_chunk``: the 14 components), of each axis for a video
            (``["height", "width", "channels"]``); None where unlabelled.
        info: a video's ``video.*`` facts (codec, pix_fmt, fps, ...).
    """

    dtype: str
    shape: tuple[int, ...]
    names: Any = None
    info: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        if self.dtype not in DTYPES:
            raise DatasetError(f"feature dtype {self.dtype!r} is not one of {DTYPES}")
        shape = tuple(int(s) for s in self.shape)
        if not shape or any(s < 1 for s in shape):
            raise DatasetError(f"feature shape {self.shape!r} must be non-empty and positive")
        if self.dtype == "video" and (len(shape) != 3 or shape[2] != 3):
            raise DatasetError(f"a video feature has shape (height, width, 3), got {shape}")
        object.__setattr__(self, "shape", shape)

    @property
    def is_scalar(self) -> bool:
        return self.shape == (1,)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"dtype": self.dtype, "shape": list(self.shape), "names": self.names}
        if self.info is not None:
            out["info"] = dict(self.info)
        return out

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> Feature:
        return cls(dtype=data["dtype"], shape=tuple(data["shape"]), names=data.get("names"), info=data.get("info"))


def default_features() -> dict[str, Feature]:
    """The five index features every frame carries (``INDEX_FEATURES``)."""
    return {
        "timestamp": Feature("float32", (1,)),
        "frame_index": Feature("int64", (1,)),
        "episode_index": Feature("int64", (1,)),
        "index": Feature("int64", (1,)),
        "task_index": Feature("int64", (1,)),
    }


def arrow_type(feature: Feature):

    base = {
        "float32": pa.float32(),
        "float64": pa.float64(),
        "int64": pa.int64(),
        "bool": pa.bool_(),
        "string": pa.string(),
    }[feature.dtype]
    if feature.is_scalar:
        return base
    for size in reversed(feature.shape):
        base = pa.list_(base, size)
    return base


def to_arrow(values: np.ndarray, feature: Feature):
    """(N, *shape) array -> an arrow column of ``arrow_type(feature)``."""
    np_dtype = {"float32": np.float32, "float64": np.float64, "int64": np.int64, "bool": np.bool_}[feature.dtype]
    arr = np.ascontiguousarray(np.asarray(values).astype(np_dtype, copy=False))
    n = arr.shape[0]
    if feature.is_scalar:
        return pa.array(arr.reshape(n))
    column = pa.array(arr.reshape(-1))
    for size in reversed(feature.shape):
        column = pa.FixedSizeListArray.from_arrays(column, size)
    return column


def leaf_path(key: str, feature: Feature) -> str:
    """The parquet path of a column's values (``action.list.element.list.element``)."""
    return key + ("" if feature.is_scalar else ".list.element" * len(feature.shape))


def from_arrow(column, feature: Feature) -> np.ndarray:
    """An arrow column (chunked or not) -> (N, *shape) numpy array (``(N,)`` for scalars)."""
    if isinstance(column, pa.ChunkedArray):
        column = column.combine_chunks()
    n = len(column)
    for _ in range(0 if feature.is_scalar else len(feature.shape)):
        column = column.flatten()
    values = column.to_numpy(zero_copy_only=False)
    return values.reshape(n) if feature.is_scalar else values.reshape((n, *feature.shape))


def read_json(path: Path) -> Any:
    """A JSON file of the layout; ``DatasetLayoutError`` when missing or malformed."""
    if not path.is_file():
        raise DatasetLayoutError(path, "missing")
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise DatasetLayoutError(path, f"unreadable JSON ({exc})") from exc


def read_parquet(path: Path, columns: Sequence[str] | None = None) -> pa.Table:
    """A parquet file of the layout (``columns``: all by default); ``DatasetLayoutError`` when unreadable."""
    if not path.is_file():
        raise DatasetLayoutError(path, "missing")
    try:
        return pq.read_table(str(path), columns=list(columns) if columns is not None else None)
    except Exception as exc:
        raise DatasetLayoutError(path, f"unreadable parquet ({type(exc).__name__}: {exc})") from exc
