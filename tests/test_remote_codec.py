"""Tests of dele_wbc.remote.codec: msgpack with numpy arrays, openpi's wire format."""

from __future__ import annotations

import msgpack
import numpy as np
import pytest

from dele_wbc.remote.codec import packb, unpackb
from dele_wbc.remote.errors import CodecError


def test_arrays_scalars_and_nesting_round_trip():
    message = {
        "images": {"head": np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)},
        "state": np.linspace(-1, 1, 5),
        "f32": np.float32(1.5),
        "i64": np.int64(-3),
        "strided": np.arange(12.0).reshape(3, 4)[:, ::2],
        "list": [1, "two", 3.0],
        "instruction": "open the door",
    }
    back = unpackb(packb(message))
    np.testing.assert_array_equal(back["images"]["head"], message["images"]["head"])
    assert back["images"]["head"].dtype == np.uint8
    np.testing.assert_array_equal(back["state"], message["state"])
    np.testing.assert_array_equal(back["strided"], message["strided"])
    assert back["f32"] == np.float32(1.5) and type(back["f32"]) is np.float32
    assert back["i64"] == -3 and type(back["i64"]) is np.int64
    assert back["list"] == [1, "two", 3.0] and back["instruction"] == "open the door"
    assert not back["state"].flags.writeable  # a view of the message's bytes


def test_the_wire_layout_is_openpi_s():
    raw = msgpack.unpackb(packb({"a": np.array([[1, 2]], dtype="<i4"), "s": np.float32(2.0), "f": np.float64(2.0)}))
    assert raw["a"] == {
        b"__ndarray__": True,
        b"data": b"\x01\x00\x00\x00\x02\x00\x00\x00",
        b"dtype": "<i4",
        b"shape": [1, 2],
    }
    assert raw["s"] == {b"__npgeneric__": True, b"data": 2.0, b"dtype": "<f4"}
    assert raw["f"] == 2.0  # np.float64 is a Python float: msgpack writes it as one (so does openpi's)


@pytest.mark.parametrize("value", [np.array([object()]), np.array([1 + 2j]), {1, 2}])
def test_values_without_a_portable_form_are_refused(value):
    with pytest.raises(CodecError):
        packb({"x": value})


@pytest.mark.parametrize(
    "data",
    [
        b"\xc1",
        b"not msgpack \xff\xff",
        "a text",
        msgpack.packb({b"__ndarray__": True, b"data": b"\x00", b"dtype": "<f8", b"shape": [2]}),
    ],
)
def test_bytes_that_are_not_a_message_are_a_codec_error(data):
    with pytest.raises(CodecError):
        unpackb(data)


def test_an_object_array_cannot_be_received():
    forged = msgpack.packb({b"__ndarray__": True, b"data": b"\x00" * 8, b"dtype": "|O", b"shape": [1]})
    with pytest.raises(CodecError, match="object"):
        unpackb(forged)
