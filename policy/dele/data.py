"""The training data interface: cached encoder features, action chunks, masks, q_t.

Training never runs the encoders: the frozen encoders' outputs of every
dataset frame are computed once and cached (``FeatureCache``), and
``ChunkDataset`` serves normalised samples from the cache. A sample is a dict:

    text         (T, text_dim) float32   the instruction's features (one per task)
    text_mask    (T,) bool               False at padded text positions
    vision       (N_v, vision_dim)       z^_t, the current views' tokens (normalised per channel)
    future       (N_v, vision_dim)       z^_{t+dt}, the same encoder at frame t + dt (normalised)
    state        (state_dim,)            q_t (normalised)
    actions      (H, action_dim)         the chunk emitted at t (normalised; gripper bits 0/1)
    action_mask  (H,) bool               False for steps past the episode's end

What a loader of the LeRobot v3 layout (written by the later ``collect``
step) must provide, as a ``FeatureCache`` (``FeatureCache.save`` writes the
folder ``train`` reads):

- per frame n (dataset order, episodes contiguous): ``vision[n]`` the frozen
  vision encoder's tokens of the frame's views (in ``DeleConfig`` view order,
  at ``image_size`` and ``vision_grid``), ``state[n]`` (``inference.observation_state``:
  q then the gripper openings, ``state_dim`` numbers), ``actions[n]`` the (H, 14) chunk label
  (``dele_wbc.actions.chunk_from_poses`` from the state at n, padded past the
  episode's end by holding the last target, i.e. zero incremental deltas and
  the last gripper bit), ``action_mask[n]`` False on those padded steps,
  ``future_index[n]`` the row of frame n + dt (dt = H steps, the chunk's span)
  clamped to the episode's last frame, ``task_index[n]``, ``episode_index[n]``
  and ``success[n]`` (the frame's episode succeeded);
- per task i: ``instructions[i]`` and its cached ``text[i]``, ``text_mask[i]``
  (``encoders.TextEncoder.encode(..., tokens=cfg.text_tokens)``);
- ``meta``: at least ``fps``, ``delta_mode`` and the encoders' names.

``synthetic.synthetic_cache`` makes a small learnable cache of the same form
for tests and smoke runs.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset

from .config import DeleConfig
from .errors import DatasetError
from .normalize import Normalizer, PolicyStats

CACHE_FILE = "features.safetensors"
"""Arrays of a feature cache folder."""
CACHE_META_FILE = "features.json"
"""Instructions and metadata of a feature cache folder."""

_ARRAYS = (
    "text",
    "text_mask",
    "vision",
    "state",
    "actions",
    "action_mask",
    "future_index",
    "task_index",
    "episode_index",
    "success",
)


@dataclass
class FeatureCache:
    """Cached encoder features and labels of a dataset's frames (see the module docstring).

    Attributes:
        text: (n_tasks, T, text_dim) float32; text_mask: (n_tasks, T) bool.
        vision: (N, N_v, vision_dim) float16 or float32.
        state: (N, state_dim) float32.
        actions: (N, H, action_dim) float32; action_mask: (N, H) bool.
        future_index, task_index, episode_index: (N,) int64.
        success: (N,) bool.
        instructions: one string per task.
        meta: JSON-serialisable facts (fps, delta_mode, encoders, source).
    """

    text: np.ndarray
    text_mask: np.ndarray
    vision: np.ndarray
    state: np.ndarray
    actions: np.ndarray
    action_mask: np.ndarray
    future_index: np.ndarray
    task_index: np.ndarray
    episode_index: np.ndarray
    success: np.ndarray
    instructions: tuple[str, ...]
    meta: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.vision.shape[0])

    def validate(self, cfg: DeleConfig | None = None) -> None:
        """Check shapes, index ranges and (with ``cfg``) sizes and encoder names against the model config.

        Raises:
            DatasetError: naming the first problem.
        """
        n = len(self)
        if n == 0:
            raise DatasetError("feature cache has no frames")
        for name, shape in (
            ("state", (n,)),
            ("actions", (n,)),
            ("action_mask", (n,)),
            ("future_index", (n,)),
            ("task_index", (n,)),
            ("episode_index", (n,)),
            ("success", (n,)),
        ):
            arr = getattr(self, name)
            if arr.shape[:1] != shape:
                raise DatasetError(f"feature cache: {name} has {arr.shape[0] if arr.ndim else 0} rows, vision {n}")
        if self.vision.ndim != 3 or self.state.ndim != 2 or self.actions.ndim != 3:
            raise DatasetError("feature cache: vision must be (N, N_v, C), state (N, S), actions (N, H, A)")
        if self.action_mask.shape != self.actions.shape[:2]:
            raise DatasetError(
                f"feature cache: action_mask {self.action_mask.shape} does not match actions {self.actions.shape[:2]}"
            )
        if self.text.ndim != 3 or self.text_mask.shape != self.text.shape[:2]:
            raise DatasetError("feature cache: text must be (n_tasks, T, D) with text_mask (n_tasks, T)")
        if len(self.instructions) != self.text.shape[0]:
            raise DatasetError(f"feature cache: {len(self.instructions)} instructions, {self.text.shape[0]} text rows")
        if np.any(self.future_index < 0) or np.any(self.future_index >= n):
            raise DatasetError("feature cache: future_index out of range")
        if np.any(self.episode_index[self.future_index] != self.episode_index):
            raise DatasetError("feature cache: a future_index points into another episode")
        if np.any(self.task_index < 0) or np.any(self.task_index >= self.text.shape[0]):
            raise DatasetError("feature cache: task_index out of range")
        for name in ("vision", "state", "actions", "text"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise DatasetError(f"feature cache: {name} has non-finite values")
        if cfg is None:
            return
        for key in ("text_encoder", "vision_encoder"):
            if key in self.meta and self.meta[key] != getattr(cfg, key):
                raise DatasetError(
                    f"feature cache: encoded with {key} {self.meta[key]!r}, the model config has {getattr(cfg, key)!r}"
                )
        expected = {
            "vision": (cfg.vision_tokens, cfg.vision_dim),
            "state": (cfg.state_dim,),
            "actions": (cfg.horizon, cfg.action_dim),
            "text": (cfg.text_tokens, cfg.text_dim),
        }
        for name, shape in expected.items():
            if getattr(self, name).shape[1:] != shape:
                raise DatasetError(
                    f"feature cache: {name} has per-sample shape {getattr(self, name).shape[1:]}, "
                    f"the model config needs {shape}"
                )
        grip = self.actions[..., list(cfg.gripper_dims)][self.action_mask]
        if grip.size and not np.all((grip == 0) | (grip == 1)):
            raise DatasetError("feature cache: gripper dimensions of the action labels must be 0 or 1")

    def save(self, folder: str | Path) -> Path:
        """Write ``features.safetensors`` and ``features.json`` into ``folder``."""
        from safetensors.numpy import save_file

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        arrays = {name: np.ascontiguousarray(getattr(self, name)) for name in _ARRAYS}
        arrays = {k: v.astype(np.uint8) if v.dtype == bool else v for k, v in arrays.items()}
        save_file(arrays, str(folder / CACHE_FILE))
        (folder / CACHE_META_FILE).write_text(
            json.dumps({"instructions": list(self.instructions), "meta": self.meta}, indent=1)
        )
        return folder

    @classmethod
    def load(cls, folder: str | Path) -> FeatureCache:
        """Read a folder written by ``save``.

        Raises:
            DatasetError: the folder or a file is missing or unreadable.
        """
        from safetensors.numpy import load_file

        folder = Path(folder)
        if not (folder / CACHE_FILE).is_file():
            hint = ""
            if (folder / "meta" / "info.json").is_file():
                hint = (
                    " (it holds a LeRobot dataset: its frames' encoder features must be cached first; "
                    "that loader comes with the collect step)"
                )
            raise DatasetError(f"{folder}: no feature cache {CACHE_FILE}{hint}")
        try:
            arrays = load_file(str(folder / CACHE_FILE))
            meta = json.loads((folder / CACHE_META_FILE).read_text())
        except Exception as exc:
            raise DatasetError(f"{folder}: feature cache unreadable ({type(exc).__name__}: {exc})") from exc
        missing = [k for k in _ARRAYS if k not in arrays]
        if missing:
            raise DatasetError(f"{folder / CACHE_FILE}: missing arrays {missing}")
        for k in ("text_mask", "action_mask", "success"):
            arrays[k] = arrays[k].astype(bool)
        cache = cls(
            **{k: arrays[k] for k in _ARRAYS},
            instructions=tuple(meta.get("instructions", ())),
            meta=dict(meta.get("meta", {})),
        )
        cache.validate()
        return cache


def concatenate_caches(caches: list[FeatureCache]) -> FeatureCache:
    """One cache of several (datasets collected apart: other seeds, other days), rows in the given order.

    Episode indices are renumbered so episodes of different caches stay apart
    (``future_index`` never crosses into another episode), ``future_index`` is
    shifted by each cache's row offset, and tasks are merged by instruction
    (the same instruction is one task, its text features taken from the first
    cache that has it). ``meta`` is the first cache's, with ``sources`` listing
    every cache's ``meta``.

    Raises:
        DatasetError: no cache, or caches whose per-sample shapes, encoders,
            delta mode or horizon differ.
    """
    if not caches:
        raise DatasetError("concatenate_caches: no cache given")
    if len(caches) == 1:
        return caches[0]
    first = caches[0]
    agree = ("delta_mode", "text_encoder", "vision_encoder", "horizon", "image_size", "vision_grid", "views")
    for i, c in enumerate(caches[1:], start=1):
        for name in ("text", "vision", "state", "actions"):
            if getattr(c, name).shape[1:] != getattr(first, name).shape[1:]:
                raise DatasetError(
                    f"concatenate_caches: cache {i} has {name} of per-sample shape {getattr(c, name).shape[1:]}, "
                    f"cache 0 {getattr(first, name).shape[1:]}"
                )
        for key in agree:
            if c.meta.get(key) != first.meta.get(key):
                raise DatasetError(
                    f"concatenate_caches: cache {i} has {key} {c.meta.get(key)!r}, cache 0 {first.meta.get(key)!r}"
                )
    instructions: list[str] = []
    text_rows: list[np.ndarray] = []
    mask_rows: list[np.ndarray] = []
    parts: dict[str, list[np.ndarray]] = {k: [] for k in _ARRAYS if k not in ("text", "text_mask")}
    row_offset = episode_offset = 0
    for c in caches:
        remap = np.empty(len(c.instructions), np.int64)
        for i, text in enumerate(c.instructions):
            if text not in instructions:
                instructions.append(text)
                text_rows.append(c.text[i])
                mask_rows.append(c.text_mask[i])
            remap[i] = instructions.index(text)
        _, episodes = np.unique(c.episode_index, return_inverse=True)
        parts["vision"].append(c.vision)
        parts["state"].append(c.state)
        parts["actions"].append(c.actions)
        parts["action_mask"].append(c.action_mask)
        parts["success"].append(c.success)
        parts["future_index"].append(c.future_index + row_offset)
        parts["task_index"].append(remap[c.task_index])
        parts["episode_index"].append(episodes.astype(np.int64) + episode_offset)
        row_offset += len(c)
        episode_offset += int(episodes.max()) + 1
    cache = FeatureCache(
        text=np.stack(text_rows),
        text_mask=np.stack(mask_rows),
        **{k: np.concatenate(v) for k, v in parts.items()},
        instructions=tuple(instructions),
        meta={**first.meta, "sources": [c.meta for c in caches]},
    )
    cache.validate()
    return cache


def compute_stats(
    cache: FeatureCache, cfg: DeleConfig, max_vision_frames: int = 4096, frames: np.ndarray | None = None
) -> PolicyStats:
    """Normalisation statistics of a cache (over ``frames``, default all).

    Actions over their valid (unpadded) steps, gripper dims left out; q_t over
    frames; vision per channel over the tokens of at most ``max_vision_frames``
    evenly spaced frames.
    """
    rows = np.arange(len(cache)) if frames is None else np.asarray(frames)
    actions = Normalizer.from_data(cache.actions[rows], cache.action_mask[rows], identity=cfg.gripper_dims)
    state = Normalizer.from_data(cache.state[rows])
    pick = rows[np.linspace(0, len(rows) - 1, min(len(rows), max_vision_frames)).astype(int)]
    vision = Normalizer.from_data(cache.vision[pick].astype(np.float32))
    return PolicyStats(actions=actions, state=state, vision=vision)


class ChunkDataset(Dataset):
    """Normalised training samples from a ``FeatureCache``.

    Args:
        cache: the features (validated against ``cfg``).
        stats: normalisation statistics (usually ``compute_stats(cache, cfg)``).
        cfg: the model config.
        success_only: keep only frames of successful episodes.

    Raises:
        DatasetError: the cache does not fit the config, or nothing is left.
    """

    def __init__(self, cache: FeatureCache, stats: PolicyStats, cfg: DeleConfig, success_only: bool = True) -> None:
        cache.validate(cfg)
        self.cache, self.stats, self.cfg = cache, stats, cfg
        self.rows = np.flatnonzero(cache.success) if success_only else np.arange(len(cache))
        if self.rows.size == 0:
            raise DatasetError("no frames to train on" + (" (no successful episode)" if success_only else ""))

    def __len__(self) -> int:
        return int(self.rows.size)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        n = int(self.rows[i])
        c, s = self.cache, self.stats
        task = int(c.task_index[n])
        as_t = lambda x: torch.as_tensor(np.asarray(x, dtype=np.float32))  # noqa: E731
        return {
            "text": as_t(c.text[task]),
            "text_mask": torch.as_tensor(c.text_mask[task]),
            "vision": as_t(s.vision.normalize(c.vision[n].astype(np.float32))),
            "future": as_t(s.vision.normalize(c.vision[int(c.future_index[n])].astype(np.float32))),
            "state": as_t(s.state.normalize(c.state[n])),
            "actions": as_t(s.actions.normalize(c.actions[n])),
            "action_mask": torch.as_tensor(c.action_mask[n]),
        }
