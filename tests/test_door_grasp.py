"""Tests of the pad-grasp test: opposed pad forces, each above a threshold."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dele_wbc.tasks.grasp import PadLoad, held_between_pads

UP, DOWN = np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0])
MAX_ANGLE = math.radians(20.0)


def _tilt(angle_deg: float) -> np.ndarray:
    a = math.radians(angle_deg)
    return np.array([math.sin(a), 0.0, math.cos(a)])


def test_pad_load_accumulates_force_and_weighted_normal():
    load = PadLoad.of([(_tilt(10.0), 3.0), (_tilt(-10.0), 3.0)])
    assert load.force == pytest.approx(6.0)
    assert load.normal == pytest.approx(UP)
    assert PadLoad().normal is None


def test_opposed_pads_above_the_force_hold():
    assert held_between_pads(PadLoad.of([(UP, 20.0)]), PadLoad.of([(DOWN, 20.0)]), 5.0, MAX_ANGLE)


@pytest.mark.parametrize("tilt, held", [(19.0, True), (21.0, False), (90.0, False), (180.0, False)])
def test_opposition_angle_threshold(tilt, held):
    """Pad R's normal at ``tilt`` degrees from exactly opposed to pad L's."""
    right = PadLoad.of([(-_tilt(tilt), 20.0)])
    assert held_between_pads(PadLoad.of([(UP, 20.0)]), right, 5.0, MAX_ANGLE) is held


@pytest.mark.parametrize("left, right", [(4.9, 20.0), (20.0, 4.9), (0.0, 20.0)])
def test_each_pad_needs_the_force(left, right):
    loads = PadLoad.of([(UP, left)] if left else []), PadLoad.of([(DOWN, right)])
    assert not held_between_pads(*loads, 5.0, MAX_ANGLE)


def test_fingertip_pinch_geometry_is_rejected():
    """Box edges at +-d/2 pinching a grip of diameter d whose axis lies delta past them push
    along (axis - edge): normals 2 atan(2 delta / d) apart; over 20 degrees from 2 mm on 21 mm."""
    d = 0.021
    for delta, held in ((0.001, True), (0.002, False), (0.005, False)):
        n_l = np.array([d / 2, 0.0, delta]) / math.hypot(d / 2, delta)
        n_r = np.array([-d / 2, 0.0, delta]) / math.hypot(d / 2, delta)
        got = held_between_pads(PadLoad.of([(n_l, 20.0)]), PadLoad.of([(n_r, 20.0)]), 5.0, MAX_ANGLE)
        assert got is held, delta
