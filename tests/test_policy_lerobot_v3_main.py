"""Tests of python -m dele.lerobot_v3: info prints the episodes; features take config overrides; bad input exits 2."""

from __future__ import annotations

import pytest
from dele.lerobot_v3.__main__ import main
from lerobot_helpers import three_episodes


def test_info_lists_the_episodes(tmp_path, capsys):
    three_episodes(tmp_path / "ds")
    assert main(["info", str(tmp_path / "ds")]) == 0
    out = capsys.readouterr().out
    assert "LeRobot v3.0, 3 episodes (2 successful), 33 frames at 30 fps" in out
    assert "episode 1: 9 frames, success False" in out


def test_a_missing_dataset_is_reported(tmp_path, capsys):
    assert main(["features", str(tmp_path / "none"), "--out", str(tmp_path / "cache")]) == 2
    assert "meta/info.json: missing" in capsys.readouterr().err


@pytest.mark.slow
def test_features_take_config_overrides(tmp_path, capsys):
    from dele.data import FeatureCache
    from lerobot_helpers import H

    three_episodes(tmp_path / "ds")
    out = tmp_path / "cache"
    last_map = ["--set", f"horizon={H}", "--set", "vision_encoder=efficientnet-lite0", "--set", "vision_dim=1280"]
    assert main(["features", str(tmp_path / "ds"), "--out", str(out), "--stride", "2", *last_map]) == 0
    cache = FeatureCache.load(out)
    assert cache.vision.shape[1:] == (27, 1280) and cache.meta["vision_encoder"] == "efficientnet-lite0"
    capsys.readouterr()
    assert main(["features", str(tmp_path / "ds"), "--out", str(out), "--set", "vision_grid=3"]) == 2
    assert "DeleConfig.vision_grid = " in capsys.readouterr().err
    assert main(["features", str(tmp_path / "ds"), "--out", str(out), "--set", "widht=3"]) == 2
    assert "no fields ['widht']" in capsys.readouterr().err
