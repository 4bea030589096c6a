"""Continue a closed dataset: the state a ``DatasetWriter`` needs to append to it.

A dataset closed early (an interrupted collection) is a valid dataset; appending
keeps every file of it as it is and writes the new episodes into new data and
video files (the v3.0 layout lets an episode's files be any of them). The
writer's state is rebuilt from what is stored: the episodes table's rows, the
tasks, the frame count, and the running statistics, replayed episode by episode
from the stored frames (the writer's statistics are of the stored values), so the
statistics of a dataset written in two goes equal those of one written at once.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import pyarrow.parquet as pq

from ..errors import DatasetError
from .layout import EPISODES_PATH
from .reader import LeRobotV3Dataset

if TYPE_CHECKING:  # pragma: no cover
    from .writer import DatasetWriter

__all__ = ["continue_dataset"]


def continue_dataset(writer: DatasetWriter) -> None:
    """Load the dataset at ``writer.root`` into ``writer`` so that its next episode is appended.

    Raises:
        DatasetError: no dataset there, or one whose features, fps or robot type are not the writer's.
    """
    root = Path(writer.root)
    ds = LeRobotV3Dataset(root)

    def kind(features, key):
        f = features.get(key)
        return None if f is None else (f.dtype, tuple(f.shape))

    mismatch = [
        k for k in sorted(set(ds.features) | set(writer.features)) if kind(ds.features, k) != kind(writer.features, k)
    ]
    if mismatch or ds.fps != writer.fps or ds.info.get("robot_type") != writer.robot_type:
        raise DatasetError(
            f"{root}: cannot append: the dataset's features {mismatch}, fps {ds.fps} or robot type "
            f"{ds.info.get('robot_type')!r} differ from the writer's"
        )
    writer.episodes = pq.read_table(str(root / EPISODES_PATH.format(chunk_index=0, file_index=0))).to_pylist()
    writer.tasks = {task: i for i, task in enumerate(ds.tasks)}
    writer.total_frames = int(ds.info["total_frames"])
    for e in range(len(writer.episodes)):
        values = ds.frames([e], columns=list(writer.data_keys), success_only=False)
        writer._add_stats(values, writer.episodes[e]["length"])
        for key in writer.video_keys:
            writer._add_image_stats(key, ds.video(key, e))
    last = writer.episodes[-1]
    writer._data_file = writer._next((last["data/chunk_index"], last["data/file_index"]))
    for key in writer.video_keys:
        used = [(row[f"videos/{key}/chunk_index"], row[f"videos/{key}/file_index"]) for row in writer.episodes]
        writer._video_file[key] = writer._next(max(used))
