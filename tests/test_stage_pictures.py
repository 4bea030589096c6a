"""``examples/stage_pictures.py``: a task's stages pictured from one expert trial."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
import stage_pictures  # noqa: E402


def test_a_caption_is_drawn_on_the_frame_and_keeps_its_size():
    frame = np.full((48, 128, 3), 128, dtype=np.uint8)
    image = stage_pictures.captioned(frame, "1. handle contact  t = 2.0 s")
    assert image.size == (128, 48)
    assert not np.array_equal(np.asarray(image), frame)


@pytest.mark.slow
def test_the_door_expert_gives_a_row_per_stage(tmp_path):
    out = tmp_path / "door.png"
    assert stage_pictures.main(["--task", "door", "--seed", "0", "--out", str(out), "--height", "48"]) == 0
    sheet = Image.open(out)
    assert sheet.size == (2 * 64, 4 * 48)  # head beside overview, the door's four stages
