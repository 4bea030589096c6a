"""Camera frames to mp4 and back, through the ffmpeg binary of ``imageio-ffmpeg``.

The default codec, ``LOSSLESS``, is ``libx264rgb -crf 0``: lossless H.264 in
RGB, so frames decode back bit-identical (the package docstring gives the
sizes and the alternatives measured).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DatasetError
from .layout import DatasetLayoutError


@dataclass(frozen=True)
class VideoCodec:
    """How camera frames become mp4 files (see the module docstring for the choice).

    Attributes:
        encoder: ffmpeg encoder name.
        encoder_pix_fmt: the pixel format the encoder is fed (frames are RGB).
        pix_fmt: the stream's pixel format, as a decoder reports it (``info.json``'s
            ``video.pix_fmt``; :func:`stream_pix_fmt` reads it back): H.264 in RGB
            is coded as planar GBR.
        codec: the codec's canonical name (``info.json``'s ``video.codec``).
        params: further ffmpeg output options.
        lossless: frames decode back bit-identical.
    """

    encoder: str = "libx264rgb"
    encoder_pix_fmt: str = "rgb24"
    pix_fmt: str = "gbrp"
    codec: str = "h264"
    params: tuple[str, ...] = ("-crf", "0", "-preset", "veryfast")
    lossless: bool = True


LOSSLESS = VideoCodec()
"""The default: lossless H.264 in RGB."""


def ffmpeg():
    try:
        import imageio_ffmpeg
    except ImportError as exc:  # pragma: no cover - a dependency of the project
        raise DatasetError("videos need imageio-ffmpeg (pip install -e .), which ships an ffmpeg binary") from exc
    return imageio_ffmpeg


class VideoFile:
    """One mp4 being written: an ffmpeg process fed RGB frames."""

    def __init__(self, path: Path, size: tuple[int, int], fps: int, codec: VideoCodec) -> None:
        self.path = path
        self.frames = 0
        path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = ffmpeg().write_frames(
            str(path),
            (size[1], size[0]),
            pix_fmt_in="rgb24",
            pix_fmt_out=codec.encoder_pix_fmt,
            fps=fps,
            codec=codec.encoder,
            quality=None,
            macro_block_size=1,
            ffmpeg_log_level="error",
            output_params=list(codec.params),
        )
        self._writer.send(None)

    def write(self, frames: np.ndarray) -> None:
        for frame in frames:
            self._writer.send(np.ascontiguousarray(frame))
        self.frames += len(frames)

    def size(self) -> int:
        return self.path.stat().st_size if self.path.exists() else 0

    def close(self) -> None:
        self._writer.close()


def stream_pix_fmt(path: str | Path) -> str:
    """The pixel format of the video stream of ``path`` as ffmpeg's decoder reports it
    (``gbrp``, ``yuv420p``, ...).

    Raises:
        DatasetLayoutError: the file is missing or unreadable.
    """
    path = Path(path)
    if not path.is_file():
        raise DatasetLayoutError(path, "video file missing")
    try:
        reader = ffmpeg().read_frames(str(path))
        meta = next(reader)
        reader.close()
    except Exception as exc:
        raise DatasetLayoutError(path, f"cannot read ({type(exc).__name__}: {exc})") from exc
    return str(meta["pix_fmt"]).split("(")[0].strip()


def decode_video(path: str | Path, start: int, count: int, shape: tuple[int, int, int], fps: float) -> np.ndarray:
    """Frames ``start .. start + count - 1`` of an mp4 as (count, H, W, 3) uint8 RGB.

    Seeks to ``(start - 1/2) / fps`` (ffmpeg decodes from the keyframe before
    and drops the frames before it, so the first frame out is frame ``start``).

    Raises:
        DatasetLayoutError: the file is missing, unreadable, or has fewer frames.
    """
    path = Path(path)
    if not path.is_file():
        raise DatasetLayoutError(path, "video file missing")
    h, w, c = shape
    input_params = ["-ss", f"{(start - 0.5) / fps:.6f}"] if start > 0 else []
    out = np.empty((count, h, w, c), dtype=np.uint8)
    n = 0
    try:
        reader = ffmpeg().read_frames(
            str(path), pix_fmt="rgb24", input_params=input_params, output_params=["-frames:v", str(count)]
        )
        meta = next(reader)
        if tuple(meta.get("size", (w, h))) != (w, h):
            reader.close()
            raise DatasetLayoutError(path, f"frames are {meta.get('size')} (w, h), info.json says {(w, h)}")
        for raw in reader:
            if n < count:
                out[n] = np.frombuffer(raw, dtype=np.uint8).reshape(h, w, c)
            n += 1
    except DatasetLayoutError:
        raise
    except Exception as exc:
        raise DatasetLayoutError(path, f"cannot decode ({type(exc).__name__}: {exc})") from exc
    if n < count:
        raise DatasetLayoutError(path, f"{n} frames from frame {start}, the episode needs {count}")
    return out
