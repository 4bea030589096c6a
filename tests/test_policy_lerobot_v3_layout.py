"""Tests of dele.lerobot_v3.layout: feature declarations, features as Arrow columns and back, named read errors."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest
from dele.errors import DatasetError
from dele.lerobot_v3 import DatasetLayoutError, Feature, default_features
from dele.lerobot_v3.layout import arrow_type, from_arrow, leaf_path, read_json, read_parquet, to_arrow


@pytest.mark.parametrize(
    ("dtype", "shape"),
    [
        ("float32", (1,)),
        ("int64", (1,)),
        ("float64", (3,)),
        ("bool", (5,)),
        ("float32", (6, 14)),
        ("float64", (2, 4, 4)),
    ],
)
def test_columns_round_trip_through_arrow(dtype, shape):
    feature = Feature(dtype, shape)
    rng = np.random.default_rng(0)
    values = rng.normal(size=(7, *shape)) > 0 if dtype == "bool" else rng.normal(size=(7, *shape)) * 100
    column = to_arrow(values, feature)
    assert column.type == arrow_type(feature) and len(column) == 7
    back = from_arrow(pa.chunked_array([column.slice(0, 3), column.slice(3)]), feature)
    want = values.astype(dtype).reshape(7) if shape == (1,) else values.astype(dtype)
    assert back.dtype == np.dtype(dtype) and np.array_equal(back, want)


def test_nested_types_and_leaf_paths():
    action = Feature("float32", (6, 14))
    assert arrow_type(action) == pa.list_(pa.list_(pa.float32(), 14), 6)
    assert leaf_path("action", action) == "action.list.element.list.element"
    assert leaf_path("timestamp", Feature("float32", (1,))) == "timestamp"
    assert arrow_type(Feature("int64", (1,))) == pa.int64()


def test_feature_declarations_are_checked():
    with pytest.raises(DatasetError, match="dtype 'float16'"):
        Feature("float16", (1,))
    with pytest.raises(DatasetError, match="non-empty and positive"):
        Feature("float32", (0,))
    with pytest.raises(DatasetError, match="height, width, 3"):
        Feature("video", (16, 16))
    video = Feature("video", [16, 24, 3], ["height", "width", "channels"], {"video.codec": "h264"})
    assert Feature.from_json(video.to_json()) == video and video.shape == (16, 24, 3)
    assert list(default_features()) == ["timestamp", "frame_index", "episode_index", "index", "task_index"]


def test_read_errors_name_the_file(tmp_path):
    with pytest.raises(DatasetLayoutError, match="x.json: missing") as info:
        read_json(tmp_path / "x.json")
    assert info.value.path == tmp_path / "x.json" and info.value.problem == "missing"
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(DatasetLayoutError, match="bad.json: unreadable JSON"):
        read_json(tmp_path / "bad.json")
    (tmp_path / "bad.parquet").write_bytes(b"PAR1 truncated")
    with pytest.raises(DatasetLayoutError, match="bad.parquet: unreadable parquet"):
        read_parquet(tmp_path / "bad.parquet")
