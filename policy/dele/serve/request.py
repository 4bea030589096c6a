"""What a request to the policy server holds, read and checked field by field.

A request is a map (``dele_wbc.remote.codec``) of:

- ``images``: ``{view: (H, W, 3) uint8}`` for each of the checkpoint's views
  (``dele.inference.VIEWS`` order), all of one shape, or one (V, H, W, 3)
  uint8 array;
- ``state``: q_t, (state_dim,) finite reals, or ``q`` and ``gripper`` as the
  environment's observation has them (joined by ``observation_state``);
- ``instruction`` (or openpi's ``prompt``): a string;
- optionally ``prefix``: ``{"actions": (m, 14), "delay": d}``, the steps that
  still run while the chunk is computed (``ChunkPrefix``: real-time chunking);
- optionally ``seed``: an int; the connection's sampler is seeded with it
  before this chunk (``DeleChunkPolicy.reset``).

Other keys are ignored. Every problem is a ``RequestError`` that names the key.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from dele_wbc.actions import ChunkPrefix
from dele_wbc.errors import ActionError

from ..errors import RequestError
from ..inference import VIEWS, observation_state


@dataclass(frozen=True, eq=False)
class ServeRequest:
    """One request's fields, checked.

    Attributes:
        images: (V, H, W, 3) uint8, the views in ``VIEWS`` order.
        state: (state_dim,) float64 q_t.
        instruction: the task's instruction.
        prefix: the steps still running, or None.
        seed: reseed the connection's sampler first, or None.
    """

    images: np.ndarray
    state: np.ndarray
    instruction: str
    prefix: ChunkPrefix | None = None
    seed: int | None = None


def parse_request(message: Any, views: int, state_dim: int) -> ServeRequest:
    """The ``ServeRequest`` in ``message`` for a checkpoint of ``views`` views and a q_t of ``state_dim``.

    Raises:
        RequestError: naming the missing or malformed key.
    """
    if not isinstance(message, Mapping):
        raise RequestError(f"a request is a map of observation fields, got {type(message).__name__}")
    return ServeRequest(
        _images(message, views),
        _state(message, state_dim),
        _instruction(message),
        _prefix(message.get("prefix")),
        _seed(message.get("seed")),
    )


def _images(message: Mapping, views: int) -> np.ndarray:
    if "images" not in message:
        raise RequestError("missing key 'images'")
    images = message["images"]
    names = VIEWS[:views]
    if isinstance(images, Mapping):
        missing = [v for v in names if v not in images]
        if missing:
            raise RequestError(f"'images' lacks the views {missing} (has {sorted(map(str, images))})")
        arrays = [_image(images[v], f"images[{v!r}]") for v in names]
        shapes = {a.shape for a in arrays}
        if len(shapes) != 1:
            by_view = {v: a.shape for v, a in zip(names, arrays, strict=True)}
            raise RequestError(f"'images' views differ in shape: {by_view}")
        return np.stack(arrays)
    if not isinstance(images, np.ndarray):
        raise RequestError(f"'images' is a map of views or a (V, H, W, 3) array, got {type(images).__name__}")
    if images.ndim != 4 or images.shape[0] != views:
        raise RequestError(f"'images' has shape {images.shape}, expected ({views}, H, W, 3) uint8")
    for i, v in enumerate(names):
        _image(images[i], f"images[{i}] ({v})")
    return images


def _image(image: Any, name: str) -> np.ndarray:
    if not isinstance(image, np.ndarray):
        raise RequestError(f"{name} is {type(image).__name__}, expected an (H, W, 3) uint8 array")
    if image.ndim != 3 or image.shape[2] != 3 or image.shape[0] == 0 or image.shape[1] == 0:
        raise RequestError(f"{name} has shape {image.shape}, expected (H, W, 3) uint8 RGB")
    if image.dtype != np.uint8:
        raise RequestError(f"{name} has dtype {image.dtype}, expected uint8")
    return image


def _real_vector(value: Any, name: str) -> np.ndarray:
    try:
        arr = np.asarray(value) if isinstance(value, (np.ndarray, list, tuple, int, float)) else None
    except ValueError:  # a ragged list
        arr = None
    if arr is None or arr.dtype.kind not in "iuf":
        raise RequestError(f"{name!r} must be an array of reals, got {type(value).__name__}")
    if not np.all(np.isfinite(arr)):
        raise RequestError(f"{name!r} has a non-finite value")
    return arr.astype(np.float64).ravel()


def _state(message: Mapping, state_dim: int) -> np.ndarray:
    if "state" in message:
        state = _real_vector(message["state"], "state")
        name = "state"
    elif "q" in message and "gripper" in message:
        state = observation_state({k: _real_vector(message[k], k) for k in ("q", "gripper")})
        name = "q and gripper"
    else:
        raise RequestError("missing key 'state' (or 'q' and 'gripper')")
    if state.shape != (state_dim,):
        raise RequestError(f"{name} hold {state.size} values, expected {state_dim}")
    return state


def _instruction(message: Mapping) -> str:
    key = "instruction" if "instruction" in message else "prompt"
    if key not in message:
        raise RequestError("missing key 'instruction' (or 'prompt')")
    if not isinstance(message[key], str):
        raise RequestError(f"{key!r} must be a string, got {type(message[key]).__name__}")
    return message[key]


def _prefix(value: Any) -> ChunkPrefix | None:
    if value is None:
        return None
    if not isinstance(value, Mapping) or "actions" not in value or "delay" not in value:
        raise RequestError("'prefix' must be a map with 'actions' (m, 14) and 'delay'")
    try:
        return ChunkPrefix(np.asarray(value["actions"]), value["delay"])
    except (ActionError, TypeError, ValueError) as exc:
        raise RequestError(f"bad 'prefix': {exc}") from exc


def _seed(value: Any) -> int | None:
    if value is None:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < 0:
        raise RequestError(f"'seed' must be an int >= 0, got {value!r}")
    return int(value)
