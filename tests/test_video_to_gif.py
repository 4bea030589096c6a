"""``examples/video_to_gif.py``: a trial's mp4 as a small animated GIF."""

from __future__ import annotations

import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
from PIL import Image

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
import video_to_gif  # noqa: E402


def _video(path: Path, n: int = 12) -> None:
    frames = np.zeros((n, 32, 48, 3), np.uint8)
    for i in range(n):
        frames[i, :, : 4 * (i + 1)] = (200, 40, 40)  # a red bar that grows frame by frame
    iio.imwrite(path, frames, fps=15, codec="libx264rgb")


def test_every_kth_frame_is_kept_at_the_given_duration(tmp_path):
    src, dst = tmp_path / "trial.mp4", tmp_path / "trial.gif"
    _video(src)
    assert video_to_gif.video_to_gif(src, dst, every=3, frame_ms=120, colors=16) == 4
    with Image.open(dst) as gif:
        assert gif.n_frames == 4
        assert gif.size == (48, 32)
        assert gif.info["duration"] == 120
        gif.seek(3)
        last = np.asarray(gif.convert("RGB"))
    # frame 9 of the video: the bar covers 40 of 48 columns
    assert last[:, :38, 0].min() > 150 and last[:, 42:, 0].max() < 50


def test_bad_arguments_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        video_to_gif.main([str(tmp_path / "absent.mp4"), str(tmp_path / "out.gif")])
    assert exc.value.code == 2
    assert "is not a file" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        video_to_gif.main([str(tmp_path / "absent.mp4"), str(tmp_path / "out.gif"), "--every", "0"])
    assert exc.value.code == 2
