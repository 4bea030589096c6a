"""Tests of dele_wbc.actions.anchor: ChunkAnchor's checks (shape, finite, rigid)."""

from __future__ import annotations

import numpy as np
import pytest

from dele_wbc.actions import (
    ChunkAnchor,
)
from dele_wbc.errors import ActionError


def test_anchor_validation():
    good = np.stack([np.eye(4), np.eye(4)])
    ChunkAnchor(ee_poses=good, base_pose=np.eye(4))
    with pytest.raises(ActionError, match="shape"):
        ChunkAnchor(ee_poses=np.eye(4), base_pose=np.eye(4))
    with pytest.raises(ActionError, match="shape"):
        ChunkAnchor(ee_poses=good, base_pose=np.eye(3))
    bad = good.copy()
    bad[1, 0, 3] = np.nan
    with pytest.raises(ActionError, match="non-finite"):
        ChunkAnchor(ee_poses=bad, base_pose=np.eye(4))
    bad = good.copy()
    bad[1, :3, :3] *= 2.0
    with pytest.raises(ActionError, match="right arm"):
        ChunkAnchor(ee_poses=bad, base_pose=np.eye(4))
    mirrored = np.diag([1.0, 1.0, -1.0, 1.0])
    with pytest.raises(ActionError, match="rigid"):
        ChunkAnchor(ee_poses=good, base_pose=mirrored)
    with pytest.raises(ActionError):
        ChunkAnchor(ee_poses="left", base_pose=None)
