"""msgpack with numpy arrays: the wire format of openpi's websocket policy protocol.

A message is one msgpack value. An ``np.ndarray`` travels as the map::

    {b"__ndarray__": True, b"data": <its bytes, C order>, b"dtype": dtype.str, b"shape": [n0, n1, ...]}

and a numpy scalar (``np.generic``) as ``{b"__npgeneric__": True, b"data": item, b"dtype": dtype.str}``
(the keys are msgpack binaries, as ``openpi_client.msgpack_numpy`` writes them, so either
side reads the other's messages). Object, void and complex dtypes are refused: they
have no portable byte form. Decoded arrays are read-only views of the message's bytes.

Errors: ``CodecError`` for a value that cannot be encoded or bytes that are not such a message.
"""

from __future__ import annotations

from typing import Any

import msgpack
import numpy as np

from .errors import CodecError

_ARRAY = b"__ndarray__"
_SCALAR = b"__npgeneric__"
_REFUSED_KINDS = "VOc"  # void, object, complex


def _encode(obj: Any) -> Any:
    if isinstance(obj, (np.ndarray, np.generic)) and obj.dtype.kind in _REFUSED_KINDS:
        raise CodecError(f"cannot send an array of dtype {obj.dtype}")
    if isinstance(obj, np.ndarray):
        return {_ARRAY: True, b"data": obj.tobytes(), b"dtype": obj.dtype.str, b"shape": list(obj.shape)}
    if isinstance(obj, np.generic):
        return {_SCALAR: True, b"data": obj.item(), b"dtype": obj.dtype.str}
    raise CodecError(f"cannot send a value of type {type(obj).__name__}")


def _decode(obj: dict) -> Any:
    if _ARRAY in obj:
        try:
            dtype = np.dtype(obj[b"dtype"])
            if dtype.kind in _REFUSED_KINDS:
                raise CodecError(f"an array of dtype {dtype} cannot be received")
            return np.ndarray(buffer=obj[b"data"], dtype=dtype, shape=tuple(obj[b"shape"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise CodecError(f"malformed array in the message ({type(exc).__name__}: {exc})") from exc
    if _SCALAR in obj:
        try:
            return np.dtype(obj[b"dtype"]).type(obj[b"data"])
        except (KeyError, TypeError, ValueError) as exc:
            raise CodecError(f"malformed numpy scalar in the message ({type(exc).__name__}: {exc})") from exc
    return obj


def packb(obj: Any) -> bytes:
    """``obj`` (dicts, lists, str, numbers, bytes, numpy arrays and scalars) as one message."""
    try:
        return msgpack.packb(obj, default=_encode)
    except CodecError:
        raise
    except (TypeError, ValueError, OverflowError) as exc:
        raise CodecError(f"cannot encode the message ({type(exc).__name__}: {exc})") from exc


def unpackb(data: bytes) -> Any:
    """The value of one message (arrays restored)."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise CodecError(f"a message is bytes, got {type(data).__name__}")
    try:
        return msgpack.unpackb(data, object_hook=_decode)
    except CodecError:
        raise
    except Exception as exc:  # msgpack's errors share no base class beyond ValueError/TypeError/its own
        raise CodecError(f"not a msgpack message ({type(exc).__name__}: {exc})") from exc
