"""Videos of trials: H.264 mp4 files from RGB frames.

A trial's frames are encoded where the trial ran (a worker process, a Ray node)
and travel back as the mp4's bytes, a few megabytes instead of the raw frames'
gigabyte; the caller's process writes them under ``video_dir`` as
``eval_episode_{i}.mp4`` (LeRobot's name), so videos land in the same place
however the trials were run.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["encode_mp4", "require_ffmpeg", "trial_fps", "video_path", "write_mp4"]


def video_path(video_dir: str | os.PathLike, episode_ix: int) -> Path:
    """Where trial ``episode_ix``'s video goes: ``video_dir / f"eval_episode_{i}.mp4"``."""
    return Path(video_dir) / f"eval_episode_{episode_ix}.mp4"


def trial_fps(n_frames: int, sim_time: float, fps: float | None) -> float:
    """``fps``, or when None the rate that plays the trial in sim time (at least 1)."""
    return float(fps) if fps else max(1.0, (n_frames - 1) / max(sim_time, 1e-9))


def require_ffmpeg() -> Any:
    """The ``imageio_ffmpeg`` module, or an ImportError that says how to install it."""
    try:
        import imageio_ffmpeg
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "writing mp4 videos needs imageio-ffmpeg (pip install imageio-ffmpeg), which ships its own ffmpeg binary"
        ) from exc
    return imageio_ffmpeg


def write_mp4(path: str | os.PathLike, frames: Sequence[np.ndarray], fps: float) -> Path:
    """Write RGB frames (each uint8 H x W x 3, all the same size) to an H.264 mp4.

    Odd frame sizes are padded by one edge row or column (yuv420p needs even
    sizes). Uses the ffmpeg binary that ships in the ``imageio-ffmpeg`` wheel.

    Raises:
        ValueError: no frames, a frame that is not uint8 H x W x 3, sizes that
            differ, or a non-positive fps.
        ImportError: ``imageio-ffmpeg`` is not installed.
    """
    if len(frames) == 0:
        raise ValueError("write_mp4 needs at least one frame")
    if not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be positive, got {fps!r}")
    first = np.asarray(frames[0])
    if first.dtype != np.uint8 or first.ndim != 3 or first.shape[2] != 3:
        raise ValueError(f"frames must be uint8 H x W x 3, frame 0 is {first.dtype} {first.shape}")
    h, w = first.shape[:2]
    pad = ((0, h % 2), (0, w % 2), (0, 0))
    ffmpeg = require_ffmpeg()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = ffmpeg.write_frames(
        str(path),
        (w + w % 2, h + h % 2),
        fps=float(fps),
        codec="libx264",
        pix_fmt_in="rgb24",
        pix_fmt_out="yuv420p",
        macro_block_size=2,
        quality=7,
        ffmpeg_log_level="error",
    )
    writer.send(None)
    try:
        for k, frame in enumerate(frames):
            frame = np.asarray(frame)
            if frame.shape != first.shape or frame.dtype != np.uint8:
                raise ValueError(f"frame {k} is {frame.dtype} {frame.shape}, frame 0 is uint8 {first.shape}")
            if h % 2 or w % 2:
                frame = np.pad(frame, pad, mode="edge")
            writer.send(np.ascontiguousarray(frame))
    finally:
        writer.close()
    return path


def encode_mp4(frames: Sequence[np.ndarray], fps: float) -> bytes:
    """The bytes of the mp4 that :func:`write_mp4` makes of ``frames`` (same checks).

    mp4 needs a seekable output, so ffmpeg writes a temporary file, read back and removed.
    """
    with tempfile.TemporaryDirectory(prefix="dele_wbc_mp4_") as tmp:
        return write_mp4(Path(tmp) / "trial.mp4", frames, fps).read_bytes()
