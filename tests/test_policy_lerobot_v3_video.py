"""Tests of dele.lerobot_v3.video: the lossless codec gives the frames back bit for bit, from any start frame."""

from __future__ import annotations

import numpy as np
import pytest
from dele.lerobot_v3 import LOSSLESS, DatasetLayoutError, decode_video
from dele.lerobot_v3.video import VideoFile, stream_pix_fmt


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    rng = np.random.default_rng(0)
    frames = rng.integers(0, 256, size=(45, 24, 32, 3), dtype=np.uint8)
    frames[:, 8:16] = np.arange(32, dtype=np.uint8)[None, None, :, None] * 8  # some structure beside the noise
    path = tmp_path_factory.mktemp("video") / "v.mp4"
    writer = VideoFile(path, (24, 32), 30, LOSSLESS)
    writer.write(frames[:20])
    writer.write(frames[20:])
    writer.close()
    return path, frames


def test_frames_decode_bit_identical(video):
    path, frames = video
    assert LOSSLESS.lossless and LOSSLESS.encoder == "libx264rgb"
    assert np.array_equal(decode_video(path, 0, 45, (24, 32, 3), 30), frames)


@pytest.mark.parametrize("start", [1, 7, 29, 44])
def test_seeking_starts_at_the_asked_frame(video, start):
    path, frames = video
    count = min(10, 45 - start)
    assert np.array_equal(decode_video(path, start, count, (24, 32, 3), 30), frames[start : start + count])


def test_decode_errors_name_the_file(video, tmp_path):
    path, _ = video
    with pytest.raises(DatasetLayoutError, match="45 frames from frame 0, the episode needs 50"):
        decode_video(path, 0, 50, (24, 32, 3), 30)
    with pytest.raises(DatasetLayoutError, match=r"frames are .* info.json says"):
        decode_video(path, 0, 5, (16, 32, 3), 30)
    with pytest.raises(DatasetLayoutError, match="missing.mp4: video file missing"):
        decode_video(tmp_path / "missing.mp4", 0, 1, (24, 32, 3), 30)


def test_the_stream_pixel_format_is_the_codecs(video, tmp_path):
    path, _ = video
    assert stream_pix_fmt(path) == LOSSLESS.pix_fmt == "gbrp"  # H.264 in RGB is coded as planar GBR
    with pytest.raises(DatasetLayoutError, match="missing.mp4: video file missing"):
        stream_pix_fmt(tmp_path / "missing.mp4")
    broken = tmp_path / "broken.mp4"
    broken.write_bytes(b"not a video")
    with pytest.raises(DatasetLayoutError, match="broken.mp4: cannot read"):
        stream_pix_fmt(broken)
