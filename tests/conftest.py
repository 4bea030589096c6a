"""Shared fixtures: the robot, and the path of the manufacturer's reference description."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

REFERENCE_DIR = Path(__file__).resolve().parents[2] / "shared" / "reference" / "astribot_s1"
REFERENCE_URDF = REFERENCE_DIR / "urdf" / "astribot_s1_urdf" / "astribot_whole_body_with_head.urdf"


@pytest.fixture(scope="session")
def robot():
    from dele_wbc.robot import load_robot

    return load_robot("astribot_s1")


@pytest.fixture(scope="session")
def reference_urdf() -> Path:
    if not REFERENCE_URDF.is_file():
        pytest.skip(
            f"the manufacturer's reference description is absent ({REFERENCE_URDF} not found); "
            "conformance against it cannot be checked on this machine"
        )
    return REFERENCE_URDF
