"""From a dataset to the ``data.FeatureCache`` that ``python -m dele.train`` reads.

The frozen encoders run once over the kept frames: every ``stride``-th frame
of each episode and its last; the future-latent target of frame t is frame
``min(t + H, last)`` (kept too, since the stride divides H).
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import DatasetError
from .reader import LeRobotV3Dataset


def training_rows(lengths: Sequence[int], stride: int, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """Which frames a feature cache keeps, and the row of each one's future frame.

    Per episode of length N, frames ``t = 0, s, 2s, ...`` and the last frame
    ``N - 1`` are kept; the future frame of t is ``min(t + H, N - 1)``, kept
    too because ``s`` divides ``H``.

    Returns:
        ``(frames, future)``: the kept frames' positions in the concatenated
        episodes (dataset order), and for each the row (in ``frames``) of its
        future frame.

    Raises:
        DatasetError: ``stride`` does not divide ``horizon``, or a bad length.
    """
    if isinstance(stride, bool) or not isinstance(stride, (int, np.integer)) or stride < 1 or horizon % stride:
        raise DatasetError(
            f"stride must be a positive divisor of the horizon H = {horizon} (so that frame t + H "
            f"is kept), got {stride!r}"
        )
    frames, future = [], []
    offset = 0
    for n in lengths:
        n = int(n)
        if n < 1:
            raise DatasetError(f"episode length must be positive, got {n}")
        t = np.unique(np.append(np.arange(0, n, stride), n - 1))
        row_of = {int(x): len(frames) + i for i, x in enumerate(t)}
        frames.extend(offset + t)
        future.extend(row_of[min(int(x) + horizon, n - 1)] for x in t)
        offset += n
    return np.asarray(frames, dtype=np.int64), np.asarray(future, dtype=np.int64)


def label_features(ds: LeRobotV3Dataset) -> tuple[str, str]:
    """The names of ``ds``'s label chunk and its pad mask: ``action_chunk`` and
    ``action_chunk_is_pad``, or in a dataset written before the per-frame ``action``
    (whose ``action`` is the (H, 14) chunk) ``action`` and ``action_is_pad``.

    Raises:
        DatasetError: neither is there.
    """
    if "action_chunk" in ds.features and "action_chunk_is_pad" in ds.features:
        return "action_chunk", "action_chunk_is_pad"
    old = ds.features.get("action")
    if old is not None and len(old.shape) == 2 and "action_is_pad" in ds.features:
        return "action", "action_is_pad"
    raise DatasetError(f"{ds.root}: no label chunk (action_chunk and action_chunk_is_pad)")


def _default_encoders(cfg) -> tuple[Callable, Callable]:
    import torch

    from ..encoders import TextEncoder, VisionEncoder

    vision = VisionEncoder(cfg.vision_encoder, image_size=cfg.image_size, grid=cfg.vision_grid)
    text = TextEncoder(cfg.text_encoder)

    def encode_views(images: np.ndarray) -> np.ndarray:
        with torch.inference_mode():
            return vision(images).numpy()

    def encode_text(instructions: list[str]) -> tuple[np.ndarray, np.ndarray]:
        features, mask = text.encode(instructions, tokens=cfg.text_tokens)
        return features.numpy(), mask.numpy()

    return encode_views, encode_text


def feature_cache(
    dataset: str | Path | LeRobotV3Dataset,
    cfg=None,
    stride: int = 1,
    success_only: bool = True,
    views: Sequence[str] | None = None,
    encode_views: Callable[[np.ndarray], np.ndarray] | None = None,
    encode_text: Callable[[list[str]], tuple[np.ndarray, np.ndarray]] | None = None,
    batch_size: int = 32,
    vision_dtype: Any = np.float16,
    progress: bool = True,
):
    """The ``data.FeatureCache`` of a dataset: what ``dele.train`` trains on.

    Per kept frame t (``training_rows``): ``vision`` the frozen encoder's
    tokens of its views, ``state`` its ``observation.state`` (q then the
    gripper openings), ``actions`` its label chunk (``label_features``, (H, 14)) with
    ``action_mask = ~action_chunk_is_pad``, ``future_index`` the row of frame
    ``min(t + H, last)``, ``task_index``, ``episode_index`` (the dataset's)
    and ``success``; per task its encoded instruction.

    Args:
        dataset: a dataset folder or an open dataset.
        cfg: the ``DeleConfig`` (default ``DeleConfig()``): encoders, image
            size, grid, text tokens; its horizon must be the dataset's H.
        stride: keep every ``stride``-th frame (a divisor of H).
        success_only: only the successful episodes (the default for training).
        views: the camera features in the model's view order (default: the
            dataset's video features in ``info.json`` order: head, left
            wrist, right wrist).
        encode_views: ``(B, V, H, W, 3) uint8 -> (B, N_v, C)``; default the
            frozen vision encoder of ``cfg``.
        encode_text: ``instructions -> (features (n, T, D), mask (n, T))``;
            default the frozen text encoder of ``cfg``.
        batch_size: frames per vision-encoder call.
        vision_dtype: storage type of the vision tokens (float16 halves the cache).

    Raises:
        DatasetError: no episode to use, a horizon that differs from ``cfg``'s, a bad stride.
    """
    from ..config import DeleConfig
    from ..data import FeatureCache

    cfg = DeleConfig() if cfg is None else cfg
    ds = dataset if isinstance(dataset, LeRobotV3Dataset) else LeRobotV3Dataset(dataset)
    views = tuple(views) if views is not None else ds.video_keys
    if len(views) != cfg.views:
        raise DatasetError(f"{ds.root}: {len(views)} views {list(views)}, the model config has {cfg.views}")
    chunk, pad = label_features(ds)
    horizon = ds.features[chunk].shape[0]
    if horizon != cfg.horizon:
        raise DatasetError(f"{ds.root}: the action labels have H = {horizon}, the model config {cfg.horizon}")
    chosen = ds.episode_indices(success_only)
    if not chosen:
        raise DatasetError(f"{ds.root}: no episode to use" + (" (no successful episode)" if success_only else ""))
    if encode_views is None or encode_text is None:
        default_views, default_text = _default_encoders(cfg)
        encode_views = encode_views or default_views
        encode_text = encode_text or default_text
    lengths = [ds.episodes[e].length for e in chosen]
    frames, future = training_rows(lengths, stride, horizon)
    columns = ["observation.state", chunk, pad, "task_index", "episode_index"]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(frames), desc="encoding frames", unit="frame", file=sys.stderr)
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("vision", *columns)}
    offset = 0
    for e, n in zip(chosen, lengths, strict=True):
        rows = frames[(frames >= offset) & (frames < offset + n)] - offset
        offset += n
        cols = ds.frames([e], columns=columns)
        for k in columns:
            parts[k].append(cols[k][rows])
        images = np.stack([ds.video(v, e)[rows] for v in views], axis=1)  # (n_kept, V, H, W, 3)
        for i in range(0, len(rows), batch_size):
            parts["vision"].append(np.asarray(encode_views(images[i : i + batch_size])).astype(vision_dtype))
            if bar is not None:
                bar.update(min(batch_size, len(rows) - i))
    if bar is not None:
        bar.close()
    text, text_mask = encode_text(list(ds.tasks))
    cat = {k: np.concatenate(v) for k, v in parts.items()}
    cache = FeatureCache(
        text=np.asarray(text, np.float32),
        text_mask=np.asarray(text_mask, bool),
        vision=cat["vision"],
        state=cat["observation.state"].astype(np.float32),
        actions=cat[chunk].astype(np.float32),
        action_mask=~cat[pad].astype(bool),
        future_index=future,
        task_index=cat["task_index"].astype(np.int64),
        episode_index=cat["episode_index"].astype(np.int64),
        success=np.asarray([ds.episodes[int(e)].success for e in cat["episode_index"]], bool),
        instructions=ds.tasks,
        meta={
            "fps": ds.fps,
            "delta_mode": ds.info.get("dele", {}).get("delta_mode"),
            "source": str(ds.root),
            "stride": int(stride),
            "horizon": int(horizon),
            "views": list(views),
            "episodes": chosen,
            "text_encoder": cfg.text_encoder,
            "vision_encoder": cfg.vision_encoder,
            "image_size": cfg.image_size,
            "vision_grid": list(cfg.vision_grid),
        },
    )
    cache.validate()
    return cache
