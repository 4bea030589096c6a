"""Pose builders and action arrays shared by the action tests (tests/test_actions_*.py).

Independent of the module under test: rotations are written out by hand or
taken from scipy.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from float_helpers import float_tol
from hypothesis import HealthCheck, settings
from scipy.spatial.transform import Rotation

from dele_wbc.actions import (
    ACTION_DIM,
    ARM_SLICES,
    ARMS,
    COMPONENTS,
    ROTATION,
    TRANSLATION,
    ActionSpec,
    ChunkAnchor,
    DeltaMode,
)

MODES = list(DeltaMode)
HYPO = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])

POSE_TERMS = 24
"""Rounded float64 operations on the longest chain of a pose test (for ``float_tol``): up to three
rotations from angles (a sine or cosine and the products of up to three of them: 5 per entry)
and their compositions (3 products summed per entry: 3 per composition)."""


def assert_pose_close(actual, desired) -> None:
    """``actual == desired`` up to ``POSE_TERMS`` float64 roundings at their magnitude."""
    np.testing.assert_allclose(actual, desired, atol=float_tol(actual, desired, terms=POSE_TERMS), rtol=0)


def rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def pose(R=None, p=(0.0, 0.0, 0.0)) -> np.ndarray:
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = p
    return T


def random_anchor(rng: np.random.Generator) -> ChunkAnchor:
    """Random base yaw and position (plus a small tilt) and random EE poses."""
    base_R = rz(rng.uniform(-math.pi, math.pi)) @ Rotation.from_rotvec(rng.normal(scale=0.05, size=3)).as_matrix()
    base = pose(base_R, rng.uniform(-3, 3, size=3))
    ee = np.stack([pose(Rotation.random(random_state=rng).as_matrix(), rng.uniform(-2, 2, size=3)) for _ in ARMS])
    return ChunkAnchor(ee_poses=ee, base_pose=base)


def random_deltas(rng: np.random.Generator, horizon: int, spec: ActionSpec) -> np.ndarray:
    deltas = np.empty((horizon, 2, 6))
    deltas[..., TRANSLATION] = rng.uniform(-spec.max_translation, spec.max_translation, size=(horizon, 2, 3))
    deltas[..., ROTATION] = rng.uniform(-spec.max_rotation, spec.max_rotation, size=(horizon, 2, 3))
    return deltas


def raw(horizon: int = 4) -> np.ndarray:
    """A valid all-zero (H, 14) action array."""
    return np.zeros((horizon, ACTION_DIM))


def col(arm: str, component: str) -> int:
    return ARM_SLICES[ARMS.index(arm)].start + COMPONENTS.index(component)


def assert_message(exc: pytest.ExceptionInfo, *parts: str) -> None:
    message = str(exc.value)
    for part in parts:
        assert part in message, f"{part!r} not in {message!r}"
