"""Tests of dele_wbc.retiming.blend: the blend's stated shape; a turned-around join keeps the limits."""

from __future__ import annotations

import numpy as np
import pytest
from retiming_helpers import RATE, assert_within_limits, continuation, make_limits, make_plan, smooth_path

from dele_wbc.limits import JointLimits
from dele_wbc.retiming import retime
from dele_wbc.retiming.blend import blend_terms


@pytest.fixture(scope="module")
def limits() -> JointLimits:
    return make_limits()


def test_join_with_an_unrelated_next_plan(limits):
    # The next chunk goes elsewhere: the start velocity is still met exactly, and
    # the blend that turns the motion around keeps the limits.
    rng = np.random.default_rng(20)
    for _ in range(3):
        cut, q_end, qd_end, _ = continuation(rng, limits, 0.5)
        other = smooth_path(rng, speed=0.5, start=q_end)
        second = retime(make_plan(other), limits, RATE, start_velocity=qd_end)
        q0, qd0 = second.sample(0.0)
        np.testing.assert_allclose(q0, q_end, atol=1e-9)
        np.testing.assert_allclose(qd0, qd_end, atol=1e-6)
        assert_within_limits(second, limits)
        assert not second.fallback


def test_blend_shape_and_its_stated_peaks():
    tb = 0.4
    dv = np.array([1.0, -2.0])
    t = np.linspace(0.0, tb, 40001)
    h, hd, hdd = blend_terms(t, dv, tb)
    np.testing.assert_allclose(h[0], 0.0)
    np.testing.assert_allclose(hd[0], dv)  # h'(0) = 1: the blend carries dv at t = 0
    np.testing.assert_allclose(h[-1], 0.0, atol=1e-15)
    np.testing.assert_allclose(hd[-1], 0.0, atol=1e-12)
    np.testing.assert_allclose(np.max(np.abs(hdd), axis=0), 4.0 / tb * np.abs(dv))  # peak |h''| = 4 / T_b
    np.testing.assert_allclose(np.max(np.abs(h), axis=0), 4.0 * tb * np.abs(dv) / 27.0, rtol=1e-8)
    # the derivatives are the derivatives
    np.testing.assert_allclose(np.gradient(h[:, 0], t), hd[:, 0], atol=1e-3)
    np.testing.assert_allclose(np.gradient(hd[:, 0], t), hdd[:, 0], atol=1e-2)
